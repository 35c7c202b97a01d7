"""Load sensing on a test rig: swash-plate pump with its regulator, flow-sharing sections, loads.

The plant step is the pipeline ``pump -> valves -> loads -> energy``. Gallery and load-node
pressures, swash angle and swash rate take one linearly-implicit step per ``sim_dt``: the load
nodes are eliminated into the gallery balance (each joins the gallery only through its section),
leaving a 2x2 system in the gallery pressure and the swash rate. Karnopp stick and the swash end
stops are handled by solving the same balance with the swash motion prescribed. The LS signal is
taken from the previous step's port pressures (the LS line's own lag). Flows in the ledger are
the linearised ones the solve used, and every power is evaluated at the step's mid-point
pressures, so each node's balance closes: ``residual`` measures only the float error.

``regulator="ls"`` is the hydromechanical FC + PC pump; ``"eh"`` the electro-hydraulic pump whose
displacement set point comes in the command (:mod:`excavator_env.circuits.electro_hydraulic`).
"""

from typing import Any, NamedTuple

import equinox as eqx
import jax
from jax import Array
from jax import numpy as jnp

from excavator_env.circuits.common import lag_step
from excavator_env.params.types import (
    BenchParams,
    DriveParams,
    FluidParams,
    HoseParams,
    LsHardware,
    SwashPumpParams,
)
from excavator_env.plant import flow_sharing, swash_pump, valves
from excavator_env.plant.fluid import capacitance, compression_energy
from excavator_env.plant.hose import hose_capacitance, hose_pressure_drop
from excavator_env.plant.pump import PumpOutput, gear_pump
from excavator_env.plant.smooth import ramp01, smooth_relu, smooth_relu_slope

LS_FADE = 0.05  # [-] spool opening over which a section's LS signal fades in


class PlantState(eqx.Module):
    """Rig state: pressures [Pa abs], swash angle [rad] and rate [rad/s], spools, set point."""

    p_sys: Array  # () gallery
    p_load: Array  # (n,) load nodes behind each section
    alpha: Array  # () swash angle
    rate: Array  # () swash rate
    spool: Array  # (n,) normalised spool positions
    alpha_set: Array  # () EH displacement set point after its filter [rad]
    speed: Array  # () shaft speed [rad/s]


class Command(NamedTuple):
    spool: Array  # (n,) [-] in [-1, 1]; the rig's sections meter in one direction (> 0)
    load_pressure: Array  # (n,) [Pa] gauge set pressure of each load valve
    displacement: Array  # () [-] EH set point in [0, 1] (ignored by the hydromechanical pump)
    speed: Array  # () [rad/s] shaft speed command


def _ls_pressure(params: BenchParams, opening: Array, p_load: Array) -> Array:
    """[Pa] highest active load pressure (tank with every section closed)."""
    p_t = params.fluid.p_tank
    weight = ramp01(opening / LS_FADE)
    return jnp.max(p_t + weight * (p_load - p_t))


def _section_flows(params: BenchParams, opening: Array, p_sys: Array, p_ls: Array, p_load: Array):
    """Section flows with their slopes w.r.t. gallery and own port pressure (LS held)."""
    block = params.ls.sections

    def flows(p_s, p_l):
        sec = flow_sharing.section_flow(block, opening, p_s, p_ls, p_l, params.orifice.p_transition)
        return sec.flow + block.leak_conductance * (p_s - p_l), sec

    (q, sec), (q_ds, _) = jax.jvp(
        flows, (p_sys, p_load), (jnp.ones_like(p_sys), jnp.zeros_like(p_load))
    )
    _, (q_dl, _) = jax.jvp(flows, (p_sys, p_load), (jnp.zeros_like(p_sys), jnp.ones_like(p_load)))
    return q, q_ds, q_dl, sec


class Supply(NamedTuple):
    """The pump linearised at the start of a step, in gallery pressure and swash angle."""

    out: PumpOutput  # delivery, its slope and the shaft power at the current angle
    dp_line: Array  # [Pa] pump-hose drop at that flow
    q_alpha: Array  # [m^3/(s rad)] delivery per swash angle
    q_ctl: Array  # [m^3/s] regulator control flow to case, and its slope
    g_ctl: Array
    q_rel: Array  # [m^3/s] main relief flow, and its slope
    g_rel: Array
    torque: Array  # [N m] net swash torque (> 0 strokes), and its slopes in p and alpha
    torque_dp: Array
    torque_da: Array


def _supply(
    hw: LsHardware,
    fl: FluidParams,
    pump_line: HoseParams,
    state: Any,
    speed: Array,
    p_ls: Array,
    regulator: str,
) -> Supply:
    """Pump delivery, regulator and swash torques at the current gallery pressure and angle."""
    pump, p_t = hw.pump, fl.p_tank
    fraction = state.alpha / pump.alpha_max
    first = gear_pump(pump.hydraulics, fl, speed, state.p_sys, fraction)
    dp_line = hose_pressure_drop(fl, pump_line, first.flow)[0]
    out = gear_pump(pump.hydraulics, fl, speed, state.p_sys + dp_line, fraction)
    q_alpha = pump.hydraulics.displacement / (2.0 * jnp.pi) * speed / pump.alpha_max
    p_g = state.p_sys - p_t
    if regulator == "ls":
        travel, dx_dp = swash_pump.ls_travel(hw.regulator, p_g, state.p_sys - p_ls)
        dx_da = jnp.zeros_like(travel)
    else:
        travel, dx_dp, dx_da = swash_pump.eh_travel(hw.eh, p_g, state.alpha, state.alpha_set)
    phi, dphi = swash_pump.control_fraction(pump, travel)
    lever = pump.actuator_area * pump.actuator_arm
    q_ctl, g_ctl = swash_pump.control_flow(pump, travel, p_g)
    q_rel, g_rel = valves.relief_flow(hw.relief, state.p_sys)
    t_press, dt_press = swash_pump.pressure_torque(pump, p_g, state.alpha)
    k_spring = (pump.spring_torque_full - pump.spring_torque_zero) / pump.alpha_max
    return Supply(
        out=out,
        dp_line=dp_line,
        q_alpha=q_alpha,
        q_ctl=q_ctl,
        g_ctl=g_ctl,
        q_rel=q_rel,
        g_rel=g_rel,
        torque=t_press + swash_pump.spring_torque(pump, state.alpha) - lever * p_g * phi,
        torque_dp=dt_press - lever * (phi + p_g * dphi * dx_dp),
        torque_da=k_spring - lever * p_g * dphi * dx_da,
    )


def _swash_solve(
    pump: SwashPumpParams,
    alpha: Array,
    rate: Array,
    sup: Supply,
    sys_diag: Array,
    sys_rhs: Array,
    dt: float,
) -> tuple[Array, Array, Array]:
    """Gallery increment, new swash angle and rate from the gallery balance
    ``sys_diag d_sys = sys_rhs + q_alpha d_alpha`` and the plate's equation of motion.

    Viscous friction is implicit, Coulomb-Stribeck explicit; stick and the end stops solve the
    gallery balance with the plate's motion prescribed.
    """
    fr = pump.friction

    def gallery_given(d_alpha):
        return (sys_rhs + sup.q_alpha * d_alpha) / sys_diag

    holding = sup.torque + sup.torque_dp * gallery_given(0.0)
    slow = jnp.abs(rate) < fr.stick_rate
    inertia = pump.inertia / dt + fr.viscous - sup.torque_da * dt
    rhs_g = sys_rhs + sup.q_alpha * dt * rate
    det = sys_diag * inertia - sup.q_alpha * dt * sup.torque_dp

    def slip(direction):
        """[sys_diag, -q_alpha dt; -torque_dp, inertia] [d_sys, d_rate] = [rhs_g, rhs_rate]."""
        t_slip = swash_pump.karnopp_slip_torque(fr, rate, direction)
        rhs_rate = sup.torque - fr.viscous * rate - t_slip + sup.torque_da * dt * rate
        d_sys = (rhs_g * inertia + sup.q_alpha * dt * rhs_rate) / det
        return d_sys, rate + (sys_diag * rhs_rate + sup.torque_dp * rhs_g) / det

    # sliding on: friction opposes the current motion; if that motion reverses within the step,
    # the plate passed through rest, where stiction decides (explicit Coulomb would chatter)
    direction = jnp.where(slow, jnp.sign(holding), jnp.sign(rate))
    d_sys_slip, rate_slip = slip(direction)
    crossed = jnp.sign(rate_slip) != direction
    d_sys_rev, rate_rev = slip(jnp.sign(holding))
    d_sys_slip = jnp.where(crossed, d_sys_rev, d_sys_slip)
    rate_slip = jnp.where(crossed, rate_rev, rate_slip)
    stick = (slow | crossed) & (jnp.abs(holding) <= fr.static)
    rate_new = jnp.where(stick, 0.0, rate_slip)
    alpha_free = alpha + dt * rate_new
    alpha_new = jnp.clip(alpha_free, 0.0, pump.alpha_max)
    at_stop = alpha_new != alpha_free
    d_sys = jnp.where(stick | at_stop, gallery_given(alpha_new - alpha), d_sys_slip)
    return d_sys, alpha_new, jnp.where(at_stop, 0.0, rate_new)


def _lags(hw: LsHardware, drive: DriveParams, state: Any, command: Any, dt: float):
    """Drive speed, spools and the EH set point: rate-limited lags, exact over the step."""
    speed = lag_step(command.speed, state.speed, drive.speed_time_constant, drive.speed_rate, dt)
    sections, pump = hw.sections, hw.pump
    spool = lag_step(
        jnp.clip(command.spool, -1.0, 1.0), state.spool, sections.time_constant, sections.rate, dt
    )
    alpha_set = lag_step(
        jnp.clip(command.displacement, 0.0, 1.0) * pump.alpha_max, state.alpha_set,
        hw.eh.time_constant, hw.eh.rate * pump.alpha_max, dt,
    )  # fmt: skip
    return speed, spool, alpha_set


def step(
    params: BenchParams, state: PlantState, command: Command, dt: float, regulator: str = "ls"
) -> tuple[PlantState, dict[str, Array]]:
    """Advance the rig by ``dt`` [s]; returns the new state and the step's energies [J]."""
    fl, hw = params.fluid, params.ls
    p_t = fl.p_tank
    speed, spool, alpha_set = _lags(hw, params.drive, state, command, dt)
    state = eqx.tree_at(lambda s: s.alpha_set, state, alpha_set)

    # valves: sections (LS from the last step), load valves, LS bleed; pump and regulator
    opening, _ = flow_sharing.spool_opening(hw.sections, spool)
    p_ls = _ls_pressure(params, opening, state.p_load)
    q_sec, q_sec_ds, q_sec_dl, sec = _section_flows(
        params, opening, state.p_sys, p_ls, state.p_load
    )
    over = state.p_load - p_t - command.load_pressure
    q_load = params.loads.conductance * smooth_relu(over, params.loads.smoothing)
    g_load = params.loads.conductance * smooth_relu_slope(over, params.loads.smoothing)
    q_bleed = hw.sections.ls_bleed * (p_ls - p_t)
    sup = _supply(hw, fl, params.pump_line, state, speed, p_ls, regulator)
    out, dp_line = sup.out, sup.dp_line

    # linearly-implicit step: load nodes first (affine in the gallery increment)
    c_l = (capacitance(fl, params.loads.volume)) / dt
    c_sys = (
        capacitance(fl, params.gallery_volume) + hose_capacitance(fl, params.pump_line)[0]
    ) / dt
    diag_l = c_l + g_load - q_sec_dl
    load_0 = (q_sec - q_load) / diag_l
    load_1 = q_sec_ds / diag_l
    sys_diag = c_sys - out.dflow_dp + sup.g_rel + sup.g_ctl
    sys_diag = sys_diag + jnp.sum(q_sec_ds + q_sec_dl * load_1)
    sys_rhs = out.flow - jnp.sum(q_sec) - sup.q_rel - sup.q_ctl - q_bleed
    sys_rhs = sys_rhs - jnp.sum(q_sec_dl * load_0)
    d_sys, alpha_new, rate_new = _swash_solve(
        hw.pump, state.alpha, state.rate, sup, sys_diag, sys_rhs, dt
    )
    d_alpha = alpha_new - state.alpha
    d_load = load_0 + load_1 * d_sys

    new = PlantState(
        p_sys=state.p_sys + d_sys,
        p_load=state.p_load + d_load,
        alpha=alpha_new,
        rate=rate_new,
        spool=spool,
        alpha_set=alpha_set,
        speed=speed,
    )

    # ledger: linearised flows at mid-point gauge pressures close every node's balance
    p_g = state.p_sys - p_t
    mid_sys = p_g + 0.5 * d_sys
    mid_load = state.p_load - p_t + 0.5 * d_load
    q_pump = out.flow + out.dflow_dp * d_sys + sup.q_alpha * d_alpha
    q_sections = q_sec + q_sec_ds * d_sys + q_sec_dl * d_load
    q_loads = q_load + g_load * d_load
    through = (mid_sys - mid_load) * q_sections
    metering = (state.p_sys - sec.p_intermediate) * q_sections
    energies = {
        "input": out.shaft_power * dt,
        "pump": (out.shaft_power - (mid_sys + dp_line) * q_pump) * dt
        + mid_sys * (sup.q_ctl + sup.g_ctl * d_sys) * dt,
        "prv": mid_sys * (sup.q_rel + sup.g_rel * d_sys) * dt,
        "valves": (jnp.sum(metering) + mid_sys * q_bleed) * dt,
        "compensators": jnp.sum(through - metering) * dt,
        "hoses": dp_line * q_pump * dt,
        "actuator_work": jnp.sum(mid_load * q_loads) * dt,
        "fluid_stored": stored_energy(params, new) - stored_energy(params, state),
    }
    return new, energies


def stored_energy(params: BenchParams, state: PlantState) -> Array:
    """[J] elastic energy of the oil in gallery, pump hose and load nodes."""
    fl = params.fluid
    c_sys = capacitance(fl, params.gallery_volume) + hose_capacitance(fl, params.pump_line)[0]
    c_load = capacitance(fl, params.loads.volume)
    return compression_energy(fl, c_sys, state.p_sys) + jnp.sum(
        compression_energy(fl, c_load, state.p_load)
    )


def initial_state(params: BenchParams, n_sections: int = 2) -> PlantState:
    """At rest: pump at full stroke, gallery and loads at tank pressure."""
    p_t = jnp.asarray(params.fluid.p_tank)
    return PlantState(
        p_sys=p_t,
        p_load=jnp.full(n_sections, params.fluid.p_tank),
        alpha=jnp.asarray(params.ls.pump.alpha_max),
        rate=jnp.asarray(0.0),
        spool=jnp.zeros(n_sections),
        alpha_set=jnp.asarray(params.ls.pump.alpha_max),
        speed=jnp.asarray(params.drive.speed_nominal),
    )


def outputs(params: BenchParams, state: PlantState) -> dict[str, Array]:
    """Measured signals: delivery, LS and load pressures, pump flow, displacement fraction."""
    fl, pump = params.fluid, params.ls.pump
    fraction = state.alpha / pump.alpha_max
    delivered = gear_pump(pump.hydraulics, fl, state.speed, state.p_sys, fraction).flow
    opening, _ = flow_sharing.spool_opening(params.ls.sections, state.spool)
    p_ls = _ls_pressure(params, opening, state.p_load)
    q_sec, _, _, sec = _section_flows(params, opening, state.p_sys, p_ls, state.p_load)
    return {
        "p_pump": state.p_sys + hose_pressure_drop(fl, params.pump_line, delivered)[0],
        "p_ls": p_ls,
        "q_pump": delivered,
        "alpha": fraction,
        "p_load": state.p_load,
        "q_sections": q_sec,
        "p_intermediate": sec.p_intermediate,
        "compensator_opening": sec.opening,
        "spool": state.spool,
    }
