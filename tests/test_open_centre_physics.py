"""The open-centre plant against theory: orifice law, load holding with leakage, PAV balance.

Each case holds a fixed command on the plant (no operator) and compares a steady state with
what the component laws predict from the parameters alone.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from excavator_env.circuits import front, open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.params.sets.jcb_micro import RPM
from excavator_env.plant import cylinder, linkage, valves
from excavator_env.plant.orifice import orifice_flow
from excavator_env.plant.pump import gear_pump
from excavator_env.rollout import as_float64, simulate_open_loop

SIM_DT = 0.002  # [s] the default physics step
N_SUB = 10  # substeps per 0.02 s command interval
VELOCITY_RTOL = 0.03  # issue 2 acceptance: steady velocity within 3 % of the orifice law
DRIFT_RTOL = 0.05  # quasi-steady: the bristles and the moment arms still change slowly
PAV_BALANCE_ATOL = 2.0e3  # [Pa] PAV lag and the gallery's compressibility at 0.5 s; margin ~1 MPa
RESISTIVE_LOAD = 1.0e6  # [Pa] inlet-side gauge pressure above which a load resists the motion


def _start(machine):
    """At rest in the digging cycle's start pose, every cylinder mid-stroke."""
    cycle = get_cycle("jcmas_digging", machine, 0.02)
    theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    return open_centre.initial_state(machine, theta0)


def _hold(machine, state0, spool, speed, n_steps):
    commands = open_centre.Command(
        spool=jnp.broadcast_to(spool, (n_steps, 3)), speed=jnp.full(n_steps, speed)
    )
    return simulate_open_loop(open_centre, machine, state0, commands, SIM_DT, N_SUB)


# (actuator, spool): directions in which the load resists the motion in the start pose, so that
# the meter-in edge, not gravity, sets the speed
RESISTED_MOVES = ((0, 0.5), (1, -0.5), (2, -0.5))


def test_steady_velocity_follows_the_orifice_law(machine):
    """Meter-in flow ``K_v a sqrt(dp) = A v`` with ``dp`` the PAV's margin plus its droop."""
    state0 = _start(machine)
    spools = jnp.array([np.eye(3)[i] * u for i, u in RESISTED_MOVES])
    n_steps, window = 60, 30  # 1.2 s; average the last 0.6 s over the boom's oil-column ringing

    def run(spool):
        return _hold(machine, state0, spool, machine.drive.speed_nominal, n_steps)[2]

    series = jax.vmap(run)(spools)
    openings = valves.edge_openings(machine.spools, spools)
    cyl, pav = machine.cylinders, machine.pav
    for case, (i, u) in enumerate(RESISTED_MOVES):
        extend = u > 0
        inlet = series["p_a" if extend else "p_b"][case, -window:, i]
        assert np.min(inlet) - machine.fluid.p_tank > RESISTIVE_LOAD
        opening = float((openings.pa if extend else openings.pb)[case, i])
        area = float((cyl.area_a if extend else cyl.area_b)[i])
        droop = pav.gradient * float(np.mean(series["state"].pav[case, -window:]))
        predicted = float(machine.spools.kv_pa[i]) * opening * np.sqrt(pav.margin + droop) / area
        measured = abs(float(np.mean(series["v"][case, -window:, i])))
        assert measured == pytest.approx(predicted, rel=VELOCITY_RTOL), (i, measured, predicted)


def _steady_drift(machine, theta, p_sys, p_gallery):
    """Per actuator: the creep velocity [m/s] at which leakage balances both chambers.

    For a trial velocity the two chamber flow balances (edge clearance leakage to the gallery
    and from the pump gallery, piston and rod-seal leakage, make-up valves) fix both pressures;
    the velocity is the one at which the piston force then balances gravity and the steady
    LuGre friction ``sign(v) g(v) + sigma_2 v`` (seed 004 eqs. 3-5 with ``dz/dt = 0``).
    """
    cyl, fl, fr = machine.cylinders, machine.fluid, machine.cylinders.friction
    _, jac = front.geometry(machine, jnp.asarray(theta))
    hold = np.asarray(-linkage.gravity_forces(machine.linkage, jnp.asarray(theta)) / jac)
    g_edge = np.asarray(machine.spools.leak_conductance)
    drift = []
    for i in range(3):
        a_a, a_b = float(cyl.area_a[i]), float(cyl.area_b[i])
        l_int, l_ext = float(cyl.leak_internal[i]), float(cyl.leak_external[i])

        def makeup(p):
            return float(valves.makeup_flow(machine.makeup, p_gallery, jnp.asarray(p))[0])

        def chambers(v, i=i, a_a=a_a, a_b=a_b, l_int=l_int, l_ext=l_ext):
            """Both pressures [Pa]: each chamber's net inflow falls monotonically with its own
            pressure; the piston seal couples them weakly, so two sweeps converge."""

            def inflow_a(p_a, p_b):
                edges = g_edge[i] * (p_sys + p_gallery - 2.0 * p_a) + makeup(p_a)
                return edges - l_int * (p_a - p_b) - a_a * v

            def inflow_b(p_b, p_a):
                edges = g_edge[i] * (p_sys + p_gallery - 2.0 * p_b) + makeup(p_b)
                return edges + l_int * (p_a - p_b) - l_ext * (p_b - fl.p_tank) + a_b * v

            p_a = p_b = p_gallery
            for _ in range(3):
                p_a = brentq(inflow_a, fl.p_vapour, 1.0e9, args=(p_b,), xtol=1e-3)
                p_b = brentq(inflow_b, fl.p_vapour, 1.0e9, args=(p_a,), xtol=1e-3)
            return p_a, p_b

        def force_error(v, i=i, a_a=a_a, a_b=a_b):
            p_a, p_b = chambers(v)
            friction = np.sign(v) * float(cylinder.lugre_g(fr, jnp.asarray(v))[i])
            piston = (p_a - fl.p_tank) * a_a - (p_b - fl.p_tank) * a_b
            return piston - friction - float(fr.sigma2[i]) * v - hold[i]

        # the load sets the direction of creep: a rod force needed outward means it sinks in
        direction = -np.sign(hold[i])
        root = brentq(lambda s, d=direction: force_error(d * s), 1e-9, 1e-3)
        drift.append(direction * root)
    return np.array(drift)


def test_closed_spools_hold_and_drift_at_the_leakage_rate(machine):
    """With spools neutral each cylinder holds the front; it creeps as its leakage predicts."""
    # 150 s: the bristles settle at sigma_0 |v| / g, 0.2 1/s for the boom, 0.04 1/s for the bucket
    n_steps, window = 7500, 500  # the drift is measured over the last 10 s
    with jax.enable_x64(True):
        params = as_float64(machine)
        state0 = as_float64(_start(machine))
        _, _, series = _hold(params, state0, jnp.zeros(3), params.drive.speed_nominal, n_steps)
        x = np.asarray(series["x"])
        state = jax.tree.map(lambda leaf: np.asarray(leaf[-1]), series["state"])
        flows = open_centre._flows(
            params, state.p_sys, state.p_a, state.p_b, state.pav, state.spool, state.speed,
            jnp.zeros(3),
        )  # fmt: skip
        predicted = _steady_drift(params, state.theta, float(state.p_sys), float(flows.p_gallery))
    measured = (x[-1] - x[-1 - window]) / (window * 0.02)
    stroke = np.asarray(machine.linkage.cylinder_stroke)
    assert np.all(np.abs(x[-1] - x[0]) < 0.1 * stroke)  # it holds: < 10 % of stroke in 150 s
    np.testing.assert_allclose(measured, predicted, rtol=DRIFT_RTOL)


def test_pav_holds_margin_plus_the_droop_of_its_spring(machine):
    """Spools neutral: the PAV bypasses all pump flow at ``margin + gradient * opening``."""
    speeds = jnp.array([1000.0, 1500.0, 2000.0, 2500.0, 3000.0]) * RPM
    state0 = _start(machine)

    def run(speed):
        state = eqx.tree_at(lambda s: s.speed, state0, speed)
        final, _, series = _hold(machine, state, jnp.zeros(3), speed, 25)
        return final, series["p_ls"][-1]

    finals, p_ls = jax.vmap(run)(speeds)
    pav, fl = machine.pav, machine.fluid
    flows = jax.vmap(
        lambda s: open_centre._flows(
            machine, s.p_sys, s.p_a, s.p_b, s.pav, s.spool, s.speed, jnp.zeros(3)
        )
    )(finals)
    droops = []
    for k in range(len(speeds)):
        p_gallery = float(flows.p_gallery[k])

        # what the spring balance predicts: the opening that passes the pump's flow
        def excess(dp, k=k, p_gallery=p_gallery):
            p_sys = p_gallery + dp
            q = float(
                gear_pump(machine.pump, fl, speeds[k], p_sys + float(flows.dp_pump_line[k])).flow
            )
            unit = float(orifice_flow(pav.flow_coefficient, dp, machine.orifice.p_transition)[0])
            return dp - pav.margin - pav.gradient * q / unit

        predicted = brentq(excess, 0.5 * pav.margin, pav.margin + 2.0 * pav.gradient)
        measured = float(finals.p_sys[k] - p_ls[k])
        assert measured == pytest.approx(predicted, abs=PAV_BALANCE_ATOL), k
        droops.append(measured - pav.margin)
    # the droop grows with the bypassed flow: the spring gradient, not a fixed set point
    assert np.all(np.diff(droops) > 0.0)
    assert droops[-1] > 0.1 * pav.gradient
