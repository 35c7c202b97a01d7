"""Fixed gear pumps into a PVG 32 open-centre group with its PAV (seed 004; DESIGN.md section 5).

The plant step is the pipeline ``pump -> valves -> hoses -> cylinders -> linkage -> energy``.
Two views of one model share every component call:

* :func:`rhs`: the continuous right-hand side (for the adaptive stiff reference solve);
* :func:`step`: the fixed-step update used everywhere else. Stiff parts are treated so that a
  2 ms step stays stable over the whole input range: the pump-gallery and chamber pressures and
  the PAV spool take one linearly-implicit (Rosenbrock-Euler) step, solved exactly through the
  star topology of the circuit (each chamber couples only to its twin and to the gallery); the
  LuGre bristles use their exact exponential update; friction and end-stop damping are implicit
  in the 3x3 velocity solve; positions follow the new velocities (symplectic Euler).
"""

from functools import partial
from typing import NamedTuple

import equinox as eqx
from jax import Array
from jax import numpy as jnp

from excavator_env.circuits import front
from excavator_env.circuits.common import lag_rate, lag_step, tank_gallery
from excavator_env.params.types import MachineParams
from excavator_env.plant import cavitation, cylinder, valves
from excavator_env.plant.fluid import capacitance, compression_energy, flow_potential
from excavator_env.plant.hose import hose_capacitance, hose_pressure_drop
from excavator_env.plant.hose import port_pressure as hose_port_pressure
from excavator_env.plant.orifice import orifice_flow
from excavator_env.plant.pump import gear_pump

_STANDBY_ITERATIONS = 8  # fixed-point sweeps for the initial PAV opening; converges in ~4


class PlantState(eqx.Module):
    """State of the open-centre plant. Pressures are absolute [Pa]; arrays (3,) are per actuator."""

    theta: Array  # [rad] relative joint angles (boom, arm, bucket)
    omega: Array  # [rad/s] joint rates
    p_a: Array  # [Pa] cap-side chamber pressures
    p_b: Array  # [Pa] rod-side chamber pressures
    p_sys: Array  # [Pa] pump gallery (PVG inlet) pressure, shape ()
    spool: Array  # [-] normalised spool positions, > 0 extends
    pav: Array  # [-] PAV opening in [0, 1], shape ()
    z: Array  # [m] LuGre bristle deflections
    speed: Array  # [rad/s] pump shaft speed, shape ()
    cavity_a: Array  # [m^3] vapour cavities of the cap sides (:mod:`plant.cavitation`)
    cavity_b: Array  # [m^3] and of the rod sides


class Command(NamedTuple):
    """Plant inputs held over a control interval."""

    spool: Array  # [-] spool commands in [-1, 1], shape (3,)
    speed: Array  # [rad/s] drive speed command, shape ()


class Flows(NamedTuple):
    """Every flow [m^3/s] of the circuit at one set of pressures, with the solver's slopes."""

    pump: Array
    pump_slope: Array
    pav: Array
    pav_slope_p: Array
    pav_slope_y: Array
    relief: Array
    relief_slope: Array
    # work-port edges; the slopes are taken with the ports following (hose.port_pressure):
    # ``pa_slope`` on (gallery - chamber) as the chamber sees it, ``pa_slope_sys`` the gallery's
    # own on its pressure, ``at_slope_sys`` the tank edge's on the gallery pressure
    pa: Array
    pa_slope: Array
    pa_slope_sys: Array
    pb: Array
    pb_slope: Array
    pb_slope_sys: Array
    at: Array
    at_slope: Array
    at_slope_sys: Array
    bt: Array
    bt_slope: Array
    bt_slope_sys: Array
    mu_a: Array
    mu_a_slope: Array
    mu_b: Array
    mu_b_slope: Array
    dp_pump_line: Array  # [Pa]
    p_gallery: Array  # [Pa] tank-gallery pressure behind return line and filter
    p_ls: Array  # [Pa]
    shaft_power: Array  # [W]


def _flows(
    params: MachineParams,
    p_sys: Array,
    p_a: Array,
    p_b: Array,
    pav_opening: Array,
    spool: Array,
    speed: Array,
    v: Array,
) -> Flows:
    """Pump -> valves -> hoses at given pressures, spool positions and cylinder velocities."""
    fl, cyl, lines = params.fluid, params.cylinders, params.lines
    # pump: the pump-line drop is evaluated at the flow delivered against gallery pressure
    first = gear_pump(params.pump, fl, speed, p_sys)
    dp_pump_line = hose_pressure_drop(fl, lines.pump_line, first.flow)[0]
    pump = gear_pump(params.pump, fl, speed, p_sys + dp_pump_line)
    # hoses: the work lines carry the valve flows (their ports solved from the piston-flow
    # guess); the return line what the rods do not store (pump flow minus rod-volume change)
    p_gallery = tank_gallery(params, pump.flow - jnp.sum((cyl.area_a - cyl.area_b) * v))
    sp, orf = params.spools, params.orifice
    open_ = valves.edge_openings(sp, spool)
    pav, pav_sp, pav_sy = valves.pav_flow(params.pav, orf, pav_opening, p_sys - p_gallery)
    relief, relief_s = valves.relief_flow(params.relief, p_sys)
    a = _work_line(params, lines.work_lines_a, open_.pa, open_.at, p_sys, p_a, p_gallery,
                   p_a + hose_pressure_drop(fl, lines.work_lines_a, cyl.area_a * v))  # fmt: skip
    b = _work_line(params, lines.work_lines_b, open_.pb, open_.bt, p_sys, p_b, p_gallery,
                   p_b + hose_pressure_drop(fl, lines.work_lines_b, -cyl.area_b * v))  # fmt: skip
    mu_a, mu_a_s = valves.makeup_flow(params.makeup, p_gallery, p_a)
    mu_b, mu_b_s = valves.makeup_flow(params.makeup, p_gallery, p_b)
    p_ls = valves.ls_pressure(sp, spool, a.port, b.port, p_gallery)
    return Flows(
        pump.flow, pump.dflow_dp, pav, pav_sp, pav_sy, relief, relief_s, a.feed, a.feed_slope,
        a.feed_slope_sys, b.feed, b.feed_slope, b.feed_slope_sys, a.drain, a.drain_slope,
        a.drain_slope_sys, b.drain, b.drain_slope, b.drain_slope_sys, mu_a, mu_a_s, mu_b,
        mu_b_s, dp_pump_line, p_gallery, p_ls, pump.shaft_power,
    )  # fmt: skip


class _WorkLine(NamedTuple):
    """Edge flows [m^3/s] of one work line of each section at its solved port pressure, (3,)."""

    port: Array  # [Pa]
    feed: Array  # gallery -> port
    feed_slope: Array  # on (gallery - chamber), as the chamber sees it
    feed_slope_sys: Array  # on the gallery pressure, as the gallery sees it
    drain: Array  # port -> tank gallery
    drain_slope: Array  # on the chamber pressure
    drain_slope_sys: Array  # on the gallery pressure


def _work_line(
    params: MachineParams, hose, feed_opening, drain_opening, p_sys, p_ch, p_gallery, guess
) -> _WorkLine:
    """Feed and drain edges of a work line, the hose between port and chamber carrying their
    difference (:func:`hose.port_pressure`)."""
    sp, orf = params.spools, params.orifice

    def edges(port):
        feed = valves.edge_flow(sp.kv_pa, feed_opening, sp.leak_conductance, p_sys - port, orf)
        drain = valves.edge_flow(sp.kv_at, drain_opening, sp.leak_conductance, port - p_gallery,
                                 orf)  # fmt: skip
        return feed, drain

    def net_flow(port):
        (feed, g_feed), (drain, g_drain) = edges(port)
        return feed - drain, -g_feed - g_drain

    port, r = hose_port_pressure(params.fluid, hose, p_ch, net_flow, guess)
    (feed, g_feed), (drain, g_drain) = edges(port)
    # the port follows: d port = s (d p_ch + r g_feed d p_sys)
    s = 1.0 / (1.0 + r * (g_feed + g_drain))
    return _WorkLine(
        port=port, feed=feed, feed_slope=g_feed * s,
        feed_slope_sys=g_feed * s * (1.0 + r * g_drain), drain=drain, drain_slope=g_drain * s,
        drain_slope_sys=g_drain * s * r * g_feed,
    )  # fmt: skip


def _net_inflows(
    params: MachineParams, f: Flows, p_a: Array, p_b: Array, v: Array
) -> tuple[Array, Array, Array, Array]:
    """Net inflows [m^3/s] of gallery and chambers, and the chamber leakage loss [W]."""
    cyl = params.cylinders
    q_ab, q_b_out, leak_loss = cylinder.leakage(cyl, params.fluid, p_a, p_b)
    f_sys = f.pump - f.pav - f.relief - jnp.sum(f.pa + f.pb)
    f_a = f.pa - f.at + f.mu_a - q_ab - cyl.area_a * v
    f_b = f.pb - f.bt + f.mu_b + q_ab - q_b_out + cyl.area_b * v
    return f_sys, f_a, f_b, leak_loss


def _hydraulic_powers(
    params: MachineParams, f: Flows, p_sys: Array, p_a: Array, p_b: Array
) -> dict[str, Array]:
    """Loss powers [W] of pump, PAV, PRV, valves and hoses for consistent flows and pressures.

    Every line's drop is taken at the flow it carries, so each hose loses ``dp(q) q >= 0``, and
    each element the oil's drop in flow potential (:func:`fluid.flow_potential`), so the fluxes
    between the nodes telescope.
    """
    fl, lines = params.fluid, params.lines
    p_t = fl.p_tank
    q_a, q_b = f.pa - f.at, f.pb - f.bt
    port_a = p_a + hose_pressure_drop(fl, lines.work_lines_a, q_a)
    port_b = p_b + hose_pressure_drop(fl, lines.work_lines_b, q_b)
    p_out = p_sys + hose_pressure_drop(fl, lines.pump_line, f.pump)[0]
    q_return = jnp.sum(f.at + f.bt - f.mu_a - f.mu_b) + f.pav + f.relief
    p_gallery = tank_gallery(params, q_return)

    def phi(p_abs: Array) -> Array:
        return flow_potential(fl, p_abs - p_t)

    phi_sys, phi_gallery, phi_a, phi_b = phi(p_sys), phi(p_gallery), phi(port_a), phi(port_b)
    metering = (
        (phi_sys - phi_a) * f.pa
        + (phi_sys - phi_b) * f.pb
        + (phi_a - phi_gallery) * f.at
        + (phi_b - phi_gallery) * f.bt
        + (phi_gallery - phi(p_a)) * f.mu_a
        + (phi_gallery - phi(p_b)) * f.mu_b
    )
    hoses = (
        (phi(p_out) - phi_sys) * f.pump
        + jnp.sum((phi_a - phi(p_a)) * q_a + (phi_b - phi(p_b)) * q_b)
        + phi_gallery * q_return
    )
    return {
        "input": f.shaft_power,
        "pump": f.shaft_power - phi(p_out) * f.pump,
        "pav": (phi_sys - phi_gallery) * f.pav,
        "prv": (phi_sys - phi_gallery) * f.relief,
        "valves": jnp.sum(metering),
        "hoses": hoses,
    }


def _capacitances(params: MachineParams, x: Array) -> tuple[Array, Array, Array]:
    """[m^3/Pa] of both chambers of each cylinder and of the pump gallery with its hose."""
    fl, lines = params.fluid, params.lines
    c_a, c_b = front.chamber_capacitances(params, x)
    c_sys = capacitance(fl, lines.pump_gallery_volume) + hose_capacitance(fl, lines.pump_line)[0]
    return c_a, c_b, c_sys


def _stored_energy(params: MachineParams, state: PlantState) -> Array:
    """[J] elastic energy of oil and hose walls in gallery and chambers."""
    fl, lines = params.fluid, params.lines
    c_sys = capacitance(fl, lines.pump_gallery_volume) + hose_capacitance(fl, lines.pump_line)[0]
    return (
        compression_energy(fl, c_sys, state.p_sys)
        + front.chamber_energy(params, state.theta, state.p_a, state.p_b)
        + cavitation.cavity_energy(fl, state.cavity_a + state.cavity_b)
    )


def _solve_pressures(
    params: MachineParams,
    state: PlantState,
    v: Array,
    c_a: Array,
    c_b: Array,
    c_sys: Array,
    target: Array,
    target_slope: Array,
    dt: float,
    f: Flows,
    held_a: Array | bool = False,
    held_b: Array | bool = False,
) -> tuple[Array, Array, Array, Array, Array, Array]:
    """One linearly-implicit step of gallery, chambers and PAV for flows linearised in ``f``.

    Each chamber couples only to its twin (leakage) and to the gallery, so the chamber increments
    are affine in the gallery increment and one scalar equation remains (an arrowhead system). A
    ``held`` chamber sits at vapour pressure and its cavity takes its balance. Returns the
    increments of gallery and chamber pressures [Pa] and of the PAV opening, and the chambers'
    volume shortfalls [m^3/s] (:func:`cavitation.cavity_volume`).
    """
    cyl, pav_p, p_v = params.cylinders, params.pav, params.fluid.p_vapour
    f_sys, f_a, f_b, _ = _net_inflows(params, f, state.p_a, state.p_b, v)
    g_ab = cyl.leak_internal
    m_a = c_a + f.pa_slope + f.at_slope - f.mu_a_slope + g_ab
    m_b = c_b + f.pb_slope + f.bt_slope - f.mu_b_slope + g_ab + cyl.leak_external
    ch = cavitation.chamber_increments(
        m_a, m_b, g_ab, f_a - state.cavity_a / dt, f_b - state.cavity_b / dt, f.pa_slope,
        f.pb_slope, held_a, held_b, p_v - state.p_a, p_v - state.p_b,
    )  # fmt: skip
    alpha_a, beta_a, alpha_b, beta_b = ch
    rhs_sys = f_sys + jnp.sum(f.pa_slope * alpha_a + f.pb_slope * alpha_b)
    lhs_sys = (
        c_sys
        - f.pump_slope
        + f.pav_slope_p
        + f.relief_slope
        + jnp.sum(f.pa_slope_sys - f.pa_slope * beta_a + f.pb_slope_sys - f.pb_slope * beta_b)
    )
    # PAV spool, implicit: y' = y + h (y*(p') - y') / (1 + h), linear in the gallery increment
    h = dt / pav_p.time_constant
    dy0, dy1 = h * (target - state.pav) / (1.0 + h), h * target_slope / (1.0 + h)
    d_sys_free = (rhs_sys - f.pav_slope_y * dy0) / (lhs_sys + f.pav_slope_y * dy1)
    dy_free = dy0 + dy1 * d_sys_free
    rate_step = pav_p.rate * dt
    y_free = state.pav + dy_free
    limited = (jnp.abs(dy_free) > rate_step) | (y_free < 0.0) | (y_free > 1.0)
    y_limited = jnp.clip(state.pav + jnp.clip(dy_free, -rate_step, rate_step), 0.0, 1.0)
    dy = jnp.where(limited, y_limited - state.pav, dy_free)
    d_sys = jnp.where(limited, (rhs_sys - f.pav_slope_y * dy) / lhs_sys, d_sys_free)
    d_a, d_b = alpha_a + beta_a * d_sys, alpha_b + beta_b * d_sys
    shortfall_a = m_a * d_a - g_ab * d_b - f_a - f.pa_slope * d_sys
    shortfall_b = m_b * d_b - g_ab * d_a - f_b - f.pb_slope * d_sys
    return d_sys, d_a, d_b, dy, shortfall_a, shortfall_b


def step(
    params: MachineParams, state: PlantState, command: Command, dt: float
) -> tuple[PlantState, dict[str, Array]]:
    """Advance the plant by ``dt`` [s]; return the new state and this step's energies [J].

    The energies carry the flows' ledger keys; ``actuator_work`` and ``fluid_stored`` are
    changes of :func:`state_energies`, which the integrator takes once per control interval.
    """
    fl, pav_p = params.fluid, params.pav
    x, jac = front.geometry(params, state.theta)
    v = jac * state.omega

    # pump drive and spools: rate-limited lags, exact over the step
    speed = lag_step(
        command.speed, state.speed, params.drive.speed_time_constant, params.drive.speed_rate, dt
    )
    spool = lag_step(
        jnp.clip(command.spool, -1.0, 1.0),
        state.spool,
        params.spools.time_constant,
        params.spools.rate,
        dt,
    )

    # valves + hoses + chambers: one linearly-implicit step of all pressures and the PAV
    f = _flows(params, state.p_sys, state.p_a, state.p_b, state.pav, spool, speed, v)
    c_a, c_b, c_sys = (c / dt for c in _capacitances(params, x))
    target, target_slope = valves.pav_target(pav_p, state.p_sys, f.p_ls)
    solve = partial(_solve_pressures, params, state, v, c_a, c_b, c_sys, target, target_slope, dt)
    d_sys, d_a, d_b, *_ = solve(f)
    # check and relief valves switch hard: linearise them again where the first solve landed
    mu_a, mu_a_s = valves.makeup_flow(params.makeup, f.p_gallery, state.p_a + d_a)
    mu_b, mu_b_s = valves.makeup_flow(params.makeup, f.p_gallery, state.p_b + d_b)
    relief, relief_s = valves.relief_flow(params.relief, state.p_sys + d_sys)
    f = f._replace(
        mu_a=mu_a - mu_a_s * d_a, mu_a_slope=mu_a_s, mu_b=mu_b - mu_b_s * d_b, mu_b_slope=mu_b_s,
        relief=relief - relief_s * d_sys, relief_slope=relief_s,
    )  # fmt: skip
    d_sys, d_a, d_b, dy, *_ = solve(f)
    # a chamber that solve still pulls below vapour pressure cavitates: hold it there
    p_v = fl.p_vapour
    held_a, held_b = state.p_a + d_a < p_v, state.p_b + d_b < p_v
    d_sys, d_a, d_b, dy, short_a, short_b = solve(f, held_a, held_b)
    p_sys = state.p_sys + d_sys
    # a held chamber sits at vapour pressure exactly (p + (p_v - p) rounds in float32)
    p_a = jnp.where(held_a, p_v, state.p_a + d_a)
    p_b = jnp.where(held_b, p_v, state.p_b + d_b)

    # the flows actually transported: the linearisation the solve used, so every node balances
    f = f._replace(
        pump=f.pump + f.pump_slope * d_sys,
        pav=f.pav + f.pav_slope_p * d_sys + f.pav_slope_y * dy,
        relief=f.relief + f.relief_slope * d_sys,
        pa=f.pa + f.pa_slope_sys * d_sys - f.pa_slope * d_a,
        pb=f.pb + f.pb_slope_sys * d_sys - f.pb_slope * d_b,
        at=f.at + f.at_slope * d_a + f.at_slope_sys * d_sys,
        bt=f.bt + f.bt_slope * d_b + f.bt_slope_sys * d_sys,
        mu_a=f.mu_a + f.mu_a_slope * d_a,
        mu_b=f.mu_b + f.mu_b_slope * d_b,
    )
    # shaft power at the new outlet pressure (the pump flow is affine in pressure: exact)
    shaft = gear_pump(params.pump, fl, speed, p_sys + f.dp_pump_line).shaft_power
    mid = ((state.p_sys + p_sys) / 2, (state.p_a + p_a) / 2, (state.p_b + p_b) / 2)
    powers = _hydraulic_powers(params, f._replace(shaft_power=shaft), *mid)

    # cylinders + linkage
    moved = front.advance(params, state.theta, state.omega, state.z, p_a, p_b, dt, x, jac)
    new = PlantState(
        theta=moved.theta, omega=moved.omega, p_a=p_a, p_b=p_b, p_sys=p_sys, spool=spool,
        pav=state.pav + dy, z=moved.z, speed=speed,
        cavity_a=cavitation.cavity_volume(held_a, state.cavity_a, short_a, dt),
        cavity_b=cavitation.cavity_volume(held_b, state.cavity_b, short_b, dt),
    )  # fmt: skip
    energies = {key: value * dt for key, value in powers.items()}
    energies["actuators"] = moved.actuators
    return new, energies


def rhs(params: MachineParams, state: PlantState, command: Command) -> tuple[PlantState, dict]:
    """Continuous-time right-hand side: ``d state / dt`` and the loss powers [W].

    The powers carry ``input`` and every loss key; ``actuator_work`` and ``fluid_stored`` follow
    from the state functions :func:`mechanical_energy` and :func:`stored_energy`.
    """
    x, jac = front.geometry(params, state.theta)
    v = jac * state.omega
    f = _flows(params, state.p_sys, state.p_a, state.p_b, state.pav, state.spool, state.speed, v)
    f_sys, f_a, f_b, _ = _net_inflows(params, f, state.p_a, state.p_b, v)
    c_a, c_b, c_sys = _capacitances(params, x)
    target, _ = valves.pav_target(params.pav, state.p_sys, f.p_ls)
    d_omega, z_dot, actuator_loss = front.rates(
        params, state.theta, state.omega, state.z, state.p_a, state.p_b
    )
    fl = params.fluid
    p_a_dot, cavity_a_dot = cavitation.chamber_rates(fl, state.p_a, state.cavity_a, f_a, c_a)
    p_b_dot, cavity_b_dot = cavitation.chamber_rates(fl, state.p_b, state.cavity_b, f_b, c_b)
    derivative = PlantState(
        theta=state.omega,
        omega=d_omega,
        p_a=p_a_dot,
        p_b=p_b_dot,
        p_sys=f_sys / c_sys,
        spool=lag_rate(
            jnp.clip(command.spool, -1.0, 1.0),
            state.spool,
            params.spools.time_constant,
            params.spools.rate,
        ),
        pav=lag_rate(target, state.pav, params.pav.time_constant, params.pav.rate),
        z=z_dot,
        speed=lag_rate(
            command.speed, state.speed, params.drive.speed_time_constant, params.drive.speed_rate
        ),
        cavity_a=cavity_a_dot,
        cavity_b=cavity_b_dot,
    )
    powers = _hydraulic_powers(params, f, state.p_sys, state.p_a, state.p_b)
    powers["actuators"] = actuator_loss
    powers["tip_power"] = front.tip_power(params, state.theta, state.omega)
    return derivative, powers


def mechanical_energy(params: MachineParams, state: PlantState) -> Array:
    """[J] potential plus kinetic energy of the front."""
    return front.mechanical_energy(params, state.theta, state.omega)


def stored_energy(params: MachineParams, state: PlantState) -> Array:
    """[J] compression energy stored in the oil."""
    return _stored_energy(params, state)


def state_energies(params: MachineParams, state: PlantState) -> dict[str, Array]:
    """[J] the state functions whose changes are ledger entries: ``actuator_work`` (mechanical
    energy with the tip load's potential) and ``fluid_stored``."""
    return {
        "actuator_work": front.work_potential(params, state.theta, state.omega),
        "fluid_stored": _stored_energy(params, state),
    }


def initial_state(params: MachineParams, theta: Array) -> PlantState:
    """A state at rest at joint angles ``theta`` with the chambers holding the load statically.

    Each cylinder's chamber on the loaded side is pressurised so the rods balance gravity exactly;
    the other chamber sits at tank pressure; the gallery at the PAV's standby pressure.
    """
    fl = params.fluid
    p_transition = params.orifice.p_transition
    p_a, p_b = front.holding_pressures(params, theta)
    zeros = jnp.zeros(3)
    speed = jnp.asarray(params.drive.speed_nominal)
    # PAV at its standby equilibrium: it bypasses the whole pump flow at margin + droop
    flow = gear_pump(params.pump, fl, speed, fl.p_tank + params.pav.margin).flow
    opening, p_sys = jnp.asarray(0.0), fl.p_tank + params.pav.margin
    for _ in range(_STANDBY_ITERATIONS):
        unit, _ = orifice_flow(params.pav.flow_coefficient, p_sys - fl.p_tank, p_transition)
        opening = jnp.clip(flow / unit, 0.0, 1.0)
        p_sys = fl.p_tank + params.pav.margin + params.pav.gradient * opening
    return PlantState(
        theta=theta,
        omega=zeros,
        p_a=p_a,
        p_b=p_b,
        p_sys=jnp.asarray(p_sys),
        spool=zeros,
        pav=opening,
        z=zeros,
        speed=speed,
        cavity_a=zeros,
        cavity_b=zeros,
    )


def outputs(params: MachineParams, state: PlantState) -> dict[str, Array]:
    """Measured signals of the plant: pressures, flows and strokes (timeseries columns, SI)."""
    x, jac = front.geometry(params, state.theta)
    v = jac * state.omega
    f = _flows(params, state.p_sys, state.p_a, state.p_b, state.pav, state.spool, state.speed, v)
    return {
        "p_pump": state.p_sys + f.dp_pump_line,
        "p_ls": f.p_ls,
        "q_pump": f.pump,
        "alpha": jnp.asarray(1.0),  # fixed displacement
        "x": x,
        "v": v,
        "p_a": state.p_a,
        "p_b": state.p_b,
        "q_a": f.pa - f.at,
        "spool": state.spool,
    }
