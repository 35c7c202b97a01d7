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
from excavator_env.circuits.common import lag_rate, lag_step
from excavator_env.params.types import MachineParams
from excavator_env.plant import cylinder, linkage, valves
from excavator_env.plant.fluid import capacitance, compression_energy
from excavator_env.plant.hose import hose_capacitance, hose_pressure_drop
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
    pa: Array
    pa_slope: Array
    pb: Array
    pb_slope: Array
    at: Array
    at_slope: Array
    bt: Array
    bt_slope: Array
    mu_a: Array
    mu_a_slope: Array
    mu_b: Array
    mu_b_slope: Array
    dp_pump_line: Array  # [Pa]
    dp_line_a: Array  # [Pa] hose drop valve port -> chamber A (odd in flow)
    dp_line_b: Array  # [Pa]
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
    # hoses: work-line drops follow the piston flow; the return line carries what the rods
    # do not store (pump flow minus rod-volume change)
    dp_line_a = hose_pressure_drop(fl, lines.work_lines_a, cyl.area_a * v)
    dp_line_b = hose_pressure_drop(fl, lines.work_lines_b, -cyl.area_b * v)
    q_return = pump.flow - jnp.sum((cyl.area_a - cyl.area_b) * v)
    dp_return = hose_pressure_drop(fl, lines.return_line, q_return)[0]
    p_gallery = fl.p_tank + dp_return + lines.filter_resistance * q_return
    port_a, port_b = p_a + dp_line_a, p_b + dp_line_b
    # valves
    sp, orf = params.spools, params.orifice
    open_ = valves.edge_openings(sp, spool)
    pa, pa_s = valves.edge_flow(sp.kv_pa, open_.pa, sp.leak_conductance, p_sys - port_a, orf)
    pb, pb_s = valves.edge_flow(sp.kv_pa, open_.pb, sp.leak_conductance, p_sys - port_b, orf)
    at, at_s = valves.edge_flow(sp.kv_at, open_.at, sp.leak_conductance, port_a - p_gallery, orf)
    bt, bt_s = valves.edge_flow(sp.kv_at, open_.bt, sp.leak_conductance, port_b - p_gallery, orf)
    mu_a, mu_a_s = valves.makeup_flow(params.makeup, p_gallery, p_a)
    mu_b, mu_b_s = valves.makeup_flow(params.makeup, p_gallery, p_b)
    pav, pav_sp, pav_sy = valves.pav_flow(params.pav, orf, pav_opening, p_sys - p_gallery)
    relief, relief_s = valves.relief_flow(params.relief, p_sys)
    p_ls = valves.ls_pressure(sp, spool, port_a, port_b, p_gallery)
    return Flows(
        pump.flow, pump.dflow_dp, pav, pav_sp, pav_sy, relief, relief_s, pa, pa_s, pb, pb_s,
        at, at_s, bt, bt_s, mu_a, mu_a_s, mu_b, mu_b_s, dp_pump_line, dp_line_a, dp_line_b,
        p_gallery, p_ls, pump.shaft_power,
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
    """Loss powers [W] of pump, PAV, PRV, valves and hoses for consistent flows and pressures."""
    p_t = params.fluid.p_tank
    port_a, port_b = p_a + f.dp_line_a, p_b + f.dp_line_b
    p_out = p_sys + f.dp_pump_line
    q_return = jnp.sum(f.at + f.bt - f.mu_a - f.mu_b) + f.pav + f.relief
    metering = (
        (p_sys - port_a) * f.pa
        + (p_sys - port_b) * f.pb
        + (port_a - f.p_gallery) * f.at
        + (port_b - f.p_gallery) * f.bt
        + (f.p_gallery - p_a) * f.mu_a
        + (f.p_gallery - p_b) * f.mu_b
    )
    hoses = (
        f.dp_pump_line * f.pump
        + jnp.sum(f.dp_line_a * (f.pa - f.at) + f.dp_line_b * (f.pb - f.bt))
        + (f.p_gallery - p_t) * q_return
    )
    return {
        "input": f.shaft_power,
        "pump": f.shaft_power - (p_out - p_t) * f.pump,
        "pav": (p_sys - f.p_gallery) * f.pav,
        "prv": (p_sys - f.p_gallery) * f.relief,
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
    return compression_energy(fl, c_sys, state.p_sys) + front.chamber_energy(
        params, state.theta, state.p_a, state.p_b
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
) -> tuple[Array, Array, Array, Array]:
    """One linearly-implicit step of gallery, chambers and PAV for flows linearised in ``f``.

    Each chamber couples only to its twin (leakage) and to the gallery, so the chamber increments
    are affine in the gallery increment and one scalar equation remains (an arrowhead system).
    Returns the increments of gallery and chamber pressures [Pa] and of the PAV opening.
    """
    cyl, pav_p = params.cylinders, params.pav
    f_sys, f_a, f_b, _ = _net_inflows(params, f, state.p_a, state.p_b, v)
    g_ab = cyl.leak_internal
    m11 = c_a + f.pa_slope + f.at_slope - f.mu_a_slope + g_ab
    m22 = c_b + f.pb_slope + f.bt_slope - f.mu_b_slope + g_ab + cyl.leak_external
    det = m11 * m22 - g_ab * g_ab
    # chamber increments as affine functions of the gallery increment: d = alpha + beta * d_sys
    alpha_a, beta_a = (m22 * f_a + g_ab * f_b) / det, (m22 * f.pa_slope + g_ab * f.pb_slope) / det
    alpha_b, beta_b = (m11 * f_b + g_ab * f_a) / det, (m11 * f.pb_slope + g_ab * f.pa_slope) / det
    rhs_sys = f_sys + jnp.sum(f.pa_slope * alpha_a + f.pb_slope * alpha_b)
    lhs_sys = (
        c_sys
        - f.pump_slope
        + f.pav_slope_p
        + f.relief_slope
        + jnp.sum(f.pa_slope * (1.0 - beta_a) + f.pb_slope * (1.0 - beta_b))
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
    return d_sys, alpha_a + beta_a * d_sys, alpha_b + beta_b * d_sys, dy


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
    d_sys, d_a, d_b, dy = solve(f)
    # check and relief valves switch hard: linearise them again where the first solve landed
    mu_a, mu_a_s = valves.makeup_flow(params.makeup, f.p_gallery, state.p_a + d_a)
    mu_b, mu_b_s = valves.makeup_flow(params.makeup, f.p_gallery, state.p_b + d_b)
    relief, relief_s = valves.relief_flow(params.relief, state.p_sys + d_sys)
    f = f._replace(
        mu_a=mu_a - mu_a_s * d_a, mu_a_slope=mu_a_s, mu_b=mu_b - mu_b_s * d_b, mu_b_slope=mu_b_s,
        relief=relief - relief_s * d_sys, relief_slope=relief_s,
    )  # fmt: skip
    d_sys, d_a, d_b, dy = solve(f)
    p_sys, p_a, p_b = state.p_sys + d_sys, state.p_a + d_a, state.p_b + d_b

    # the flows actually transported: the linearisation the solve used, so every node balances
    f = f._replace(
        pump=f.pump + f.pump_slope * d_sys,
        pav=f.pav + f.pav_slope_p * d_sys + f.pav_slope_y * dy,
        relief=f.relief + f.relief_slope * d_sys,
        pa=f.pa + f.pa_slope * (d_sys - d_a),
        pb=f.pb + f.pb_slope * (d_sys - d_b),
        at=f.at + f.at_slope * d_a,
        bt=f.bt + f.bt_slope * d_b,
        mu_a=f.mu_a + f.mu_a_slope * d_a,
        mu_b=f.mu_b + f.mu_b_slope * d_b,
    )
    # shaft power at the new outlet pressure (the pump flow is affine in pressure: exact)
    shaft = gear_pump(params.pump, fl, speed, p_sys + f.dp_pump_line).shaft_power
    powers = _hydraulic_powers(params, f._replace(shaft_power=shaft), p_sys, p_a, p_b)

    # cylinders + linkage
    moved = front.advance(params, state.theta, state.omega, state.z, p_a, p_b, dt, x, jac)
    new = PlantState(
        theta=moved.theta, omega=moved.omega, p_a=p_a, p_b=p_b, p_sys=p_sys, spool=spool,
        pav=state.pav + dy, z=moved.z, speed=speed,
    )  # fmt: skip
    energies = {key: value * dt for key, value in powers.items()}
    energies["actuators"] = moved.actuators
    return new, energies


def rhs(params: MachineParams, state: PlantState, command: Command) -> tuple[PlantState, dict]:
    """Continuous-time right-hand side: ``d state / dt`` and the loss powers [W].

    The powers carry ``input`` and every loss key; ``actuator_work`` and ``fluid_stored`` follow
    from the state functions :func:`mechanical_energy` and :func:`stored_energy`.
    """
    lk = params.linkage
    x, jac = front.geometry(params, state.theta)
    v = jac * state.omega
    f = _flows(params, state.p_sys, state.p_a, state.p_b, state.pav, state.spool, state.speed, v)
    f_sys, f_a, f_b, _ = _net_inflows(params, f, state.p_a, state.p_b, v)
    c_a, c_b, c_sys = _capacitances(params, x)
    target, _ = valves.pav_target(params.pav, state.p_sys, f.p_ls)
    d_omega, z_dot, actuator_loss = front.rates(
        params, state.theta, state.omega, state.z, state.p_a, state.p_b
    )
    derivative = PlantState(
        theta=state.omega,
        omega=d_omega,
        p_a=f_a / c_a,
        p_b=f_b / c_b,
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
    )
    powers = _hydraulic_powers(params, f, state.p_sys, state.p_a, state.p_b)
    powers["actuators"] = actuator_loss
    powers["tip_power"] = jnp.sum(lk.tip_force * linkage.tip_velocity(lk, state.theta, state.omega))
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
