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

from collections.abc import Callable
from functools import partial
from typing import Any, NamedTuple

import equinox as eqx
import jax
from jax import Array
from jax import numpy as jnp

from excavator_env.circuits import front
from excavator_env.circuits.common import lag_rate, lag_step, tank_gallery
from excavator_env.params.types import (
    BenchParams,
    DriveParams,
    FluidParams,
    HoseParams,
    LsHardware,
    MachineParams,
    SwashPumpParams,
)
from excavator_env.plant import cavitation, cylinder, flow_sharing, swash_pump, valves
from excavator_env.plant.fluid import capacitance, compression_energy, flow_potential
from excavator_env.plant.hose import hose_capacitance, hose_pressure_drop
from excavator_env.plant.hose import port_pressure as hose_port_pressure
from excavator_env.plant.pump import PumpOutput, gear_pump
from excavator_env.plant.smooth import smooth_relu, smooth_relu_slope


class BenchState(eqx.Module):
    """Rig state: pressures [Pa abs], swash angle [rad] and rate [rad/s], spools, set point."""

    p_sys: Array  # () gallery
    p_load: Array  # (n,) load nodes behind each section
    alpha: Array  # () swash angle
    rate: Array  # () swash rate
    spool: Array  # (n,) normalised spool positions
    alpha_set: Array  # () EH displacement set point after its filter [rad]
    speed: Array  # () shaft speed [rad/s]


class Command(NamedTuple):
    """Plant inputs held over a control interval."""

    spool: Array  # (n,) [-] in [-1, 1], > 0 extends (the rig's sections meter one way only)
    speed: Array  # () [rad/s] shaft speed command
    displacement: Array | float = 1.0  # [-] EH set point in [0, 1] (the LS pump ignores it)
    load_pressure: Array | None = None  # (n,) [Pa] gauge set pressures of the rig's load valves


def _ls_pressure(
    params: BenchParams | MachineParams, opening: Array, p_sys: Array, p_load: Array
) -> Array:
    """[Pa] the sections' LS signal, their highest intermediate pressure (:func:`ls_signal`)."""
    return flow_sharing.ls_signal(
        params.ls.sections, opening, p_sys, p_load, params.fluid.p_tank, params.orifice.p_transition
    )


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
    return q, *flow_sharing.passive_slopes(q_ds, q_dl), sec


class Supply(NamedTuple):
    """The pump linearised at the start of a step, in gallery pressure and swash angle."""

    out: PumpOutput  # delivery, its slope and the shaft power at the current angle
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
    landing: tuple[Array, Array] = (0.0, 0.0),
) -> Supply:
    """Pump delivery, regulator and swash torques at the current gallery pressure and angle.

    The regulator's spool travel is linearised at ``landing`` (gallery and angle increments
    where a first solve of the step landed): its two branches (FC or PC; angle loop or PC) meet
    in a kink, and the branch active at the start of a step can be the wrong one by its end.
    """
    pump, p_t = hw.pump, fl.p_tank
    d_sys, d_alpha = landing
    fraction = state.alpha / pump.alpha_max
    first = gear_pump(pump.hydraulics, fl, speed, state.p_sys, fraction)
    dp_line = hose_pressure_drop(fl, pump_line, first.flow)[0]
    out = gear_pump(pump.hydraulics, fl, speed, state.p_sys + dp_line, fraction)
    q_alpha = pump.hydraulics.displacement / (2.0 * jnp.pi) * speed / pump.alpha_max
    p_g = state.p_sys - p_t
    if regulator == "ls":
        travel, dx_dp = swash_pump.ls_travel(hw.regulator, p_g + d_sys, state.p_sys + d_sys - p_ls)
        dx_da = jnp.zeros_like(travel)
    else:
        travel, dx_dp, dx_da = swash_pump.eh_travel(
            hw.eh, p_g + d_sys, state.alpha + d_alpha, state.alpha_set
        )
    travel = travel - dx_dp * d_sys - dx_da * d_alpha
    phi, dphi = swash_pump.control_fraction(pump, travel)
    lever = pump.actuator_area * pump.actuator_arm
    q_ctl, g_ctl = swash_pump.control_flow(pump, travel, p_g)
    q_rel, g_rel = valves.relief_flow(hw.relief, state.p_sys)
    t_press, dt_press = swash_pump.pressure_torque(pump, p_g, state.alpha)
    k_spring = (pump.spring_torque_full - pump.spring_torque_zero) / pump.alpha_max
    return Supply(
        out=out,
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


def _lags(hw: LsHardware, drive: DriveParams, state: Any, command: Any, lag: Callable):
    """Drive speed, spools and the EH set point: rate-limited first-order lags, through ``lag``
    (``lag_step`` over a step, or ``lag_rate`` for their time derivatives)."""
    speed = lag(command.speed, state.speed, drive.speed_time_constant, drive.speed_rate)
    sections, pump = hw.sections, hw.pump
    spool = lag(jnp.clip(command.spool, -1.0, 1.0), state.spool, sections.time_constant,
                sections.rate)  # fmt: skip
    alpha_set = lag(
        jnp.clip(command.displacement, 0.0, 1.0) * pump.alpha_max, state.alpha_set,
        hw.eh.time_constant, hw.eh.rate * pump.alpha_max,
    )  # fmt: skip
    return speed, spool, alpha_set


def _bench_step(
    params: BenchParams, state: BenchState, command: Command, dt: float, regulator: str
) -> tuple[BenchState, dict[str, Array]]:
    fl, hw = params.fluid, params.ls
    p_t = fl.p_tank
    speed, spool, alpha_set = _lags(hw, params.drive, state, command, partial(lag_step, dt=dt))
    state = eqx.tree_at(lambda s: s.alpha_set, state, alpha_set)

    # valves: sections (LS from the last step), load valves, LS bleed; pump and regulator
    opening, _ = flow_sharing.spool_opening(hw.sections, spool)
    p_ls = _ls_pressure(params, opening, state.p_sys, state.p_load)
    q_sec, q_sec_ds, q_sec_dl, sec = _section_flows(
        params, opening, state.p_sys, p_ls, state.p_load
    )
    over = state.p_load - p_t - command.load_pressure
    q_load = params.loads.conductance * smooth_relu(over, params.loads.smoothing)
    g_load = params.loads.conductance * smooth_relu_slope(over, params.loads.smoothing)
    q_bleed = hw.sections.ls_bleed * (p_ls - p_t)
    sup = _supply(hw, fl, params.pump_line, state, speed, p_ls, regulator)
    out = sup.out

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

    new = BenchState(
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
    dp_line = hose_pressure_drop(fl, params.pump_line, q_pump)[0]  # at the flow it carries
    q_sections = q_sec + q_sec_ds * d_sys + q_sec_dl * d_load
    q_loads = q_load + g_load * d_load
    # each element drops the oil's flow potential (fluid.flow_potential), so the fluxes telescope
    phi_sys, phi_load = flow_potential(fl, mid_sys), flow_potential(fl, mid_load)
    phi_line = flow_potential(fl, mid_sys + dp_line)
    phi_metering = flow_potential(fl, state.p_sys - p_t)
    through = (phi_sys - phi_load) * q_sections
    metering = (phi_metering - flow_potential(fl, sec.p_intermediate - p_t)) * q_sections
    energies = {
        "input": out.shaft_power * dt,
        "pump": (out.shaft_power - phi_line * q_pump) * dt
        + phi_sys * (sup.q_ctl + sup.g_ctl * d_sys) * dt,
        "prv": phi_sys * (sup.q_rel + sup.g_rel * d_sys) * dt,
        "valves": (jnp.sum(metering) + phi_sys * q_bleed) * dt,
        "compensators": jnp.sum(through - metering) * dt,
        "hoses": (phi_line - phi_sys) * q_pump * dt,
        "actuator_work": jnp.sum(phi_load * q_loads) * dt,
    }
    return new, energies


def _bench_stored_energy(params: BenchParams, state: BenchState) -> Array:
    fl = params.fluid
    c_sys = capacitance(fl, params.gallery_volume) + hose_capacitance(fl, params.pump_line)[0]
    c_load = capacitance(fl, params.loads.volume)
    return compression_energy(fl, c_sys, state.p_sys) + jnp.sum(
        compression_energy(fl, c_load, state.p_load)
    )


def _bench_initial_state(params: BenchParams) -> BenchState:
    n_sections = params.loads.volume.shape[0]
    p_t = jnp.asarray(params.fluid.p_tank)
    return BenchState(
        p_sys=p_t,
        p_load=jnp.full(n_sections, params.fluid.p_tank),
        alpha=jnp.asarray(params.ls.pump.alpha_max),
        rate=jnp.asarray(0.0),
        spool=jnp.zeros(n_sections),
        alpha_set=jnp.asarray(params.ls.pump.alpha_max),
        speed=jnp.asarray(params.drive.speed_nominal),
    )


def _bench_outputs(params: BenchParams, state: BenchState) -> dict[str, Array]:
    fl, pump = params.fluid, params.ls.pump
    fraction = state.alpha / pump.alpha_max
    delivered = gear_pump(pump.hydraulics, fl, state.speed, state.p_sys, fraction).flow
    opening, _ = flow_sharing.spool_opening(params.ls.sections, state.spool)
    p_ls = _ls_pressure(params, opening, state.p_sys, state.p_load)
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


class ExcavatorState(eqx.Module):
    """State of an excavator on the LS or EH circuit; pressures absolute [Pa], arrays (3,)."""

    theta: Array  # [rad] relative joint angles
    omega: Array  # [rad/s]
    p_a: Array  # [Pa] cap-side chambers
    p_b: Array  # [Pa] rod-side chambers
    p_sys: Array  # () pump gallery
    spool: Array  # [-] section spools, > 0 extends
    alpha: Array  # () [rad] swash angle
    rate: Array  # () [rad/s] swash rate
    alpha_set: Array  # () [rad] EH set point after its filter
    z: Array  # [m] LuGre bristles
    speed: Array  # () [rad/s]
    cavity_a: Array  # [m^3] vapour cavities of the cap sides (:mod:`plant.cavitation`)
    cavity_b: Array  # [m^3] and of the rod sides


class _Side(NamedTuple):
    """One work line of the three sections (arrays (3,)): its valve flows [m^3/s] at the solved
    port pressure, and their slopes w.r.t. gallery and chamber pressure with the port following
    (:func:`hose.port_pressure`)."""

    port: Array  # [Pa] valve port
    p_c: Array  # [Pa] intermediate pressure of the meter-in path
    meter_in: Array  # gallery -> port through metering edge and compensator
    in_ds: Array  # d meter_in / d gallery (what the gallery sees)
    in_dc: Array  # d meter_in / d chamber
    meter_out: Array  # port -> tank gallery
    out_ds: Array
    out_dc: Array
    net_ds: Array  # d (meter_in - meter_out) / d gallery (what the chamber sees)


def _excavator_side(
    params: MachineParams, hose: HoseParams, opening_in, opening_out, p_sys, p_ch, guess, p_ls,
    p_gal,
) -> _Side:  # fmt: skip
    """Flow-sharing meter-in with its compensator into the port, meter-out to the tank gallery."""
    block, orifice = params.ls.sections, params.orifice

    def meter_in(p_s, port):
        sec = flow_sharing.section_flow(block, opening_in, p_s, p_ls, port, orifice.p_transition)
        return sec.flow, sec.p_intermediate

    def meter_out(port):
        return valves.edge_flow(
            block.kv_out, opening_out, block.leak_conductance, port - p_gal, orifice
        )

    def net_flow(port):
        (q_in, _), (q_in_port, _) = jax.jvp(
            lambda pp: meter_in(p_sys, pp), (port,), (jnp.ones_like(port),)
        )
        q_out, g_out = meter_out(port)
        return q_in - q_out, flow_sharing.passive_slopes(0.0, q_in_port)[1] - g_out

    port, r = hose_port_pressure(params.fluid, hose, p_ch, net_flow, guess)
    (q_in, p_c), (q_in_s, _) = jax.jvp(
        meter_in, (p_sys, port), (jnp.ones_like(p_sys), jnp.zeros_like(port))
    )
    _, (q_in_port, _) = jax.jvp(
        meter_in, (p_sys, port), (jnp.zeros_like(p_sys), jnp.ones_like(port))
    )
    q_in_s, q_in_port = flow_sharing.passive_slopes(q_in_s, q_in_port)
    q_out, g_out = meter_out(port)
    # the port follows: d port = s (d p_ch + r q_in_s d p_sys)
    s = 1.0 / (1.0 + r * (g_out - q_in_port))
    return _Side(
        port=port, p_c=p_c, meter_in=q_in, in_ds=q_in_s * (1.0 + q_in_port * s * r),
        in_dc=q_in_port * s, meter_out=q_out, out_ds=g_out * s * r * q_in_s, out_dc=g_out * s,
        net_ds=q_in_s * s,
    )  # fmt: skip


def _excavator_ls(
    params: MachineParams, spool: Array, p_sys: Array, port_a: Array, port_b: Array
) -> Array:
    """[Pa] LS signal of the six meter-in paths: each section reports the path it feeds."""
    block, p_t, p_tr = params.ls.sections, params.fluid.p_tank, params.orifice.p_transition
    extend, retract = flow_sharing.spool_opening(block, spool)
    return jnp.maximum(
        flow_sharing.ls_signal(block, extend, p_sys, port_a, p_t, p_tr),
        flow_sharing.ls_signal(block, retract, p_sys, port_b, p_t, p_tr),
    )


def _excavator_gallery_capacitance(params: MachineParams) -> Array:
    fl, lines = params.fluid, params.lines
    return capacitance(fl, lines.pump_gallery_volume) + hose_capacitance(fl, lines.pump_line)[0]


class _Valves(NamedTuple):
    """The front's geometry and every flow of the excavator's valves at one state's pressures."""

    x: Array  # [m] strokes (3,)
    jac: Array  # [m/rad] stroke rates per joint rate (3,)
    v: Array  # [m/s] piston velocities (3,)
    p_ls: Array  # [Pa] LS signal
    sup: Supply  # pump and regulator
    p_gal: Array  # [Pa] tank gallery
    a: _Side  # cap-side work lines
    b: _Side  # rod-side work lines
    q_bleed: Array  # [m^3/s] LS-line bleed to tank
    q_ab: Array  # [m^3/s] internal leakage A -> B (3,)
    q_b_out: Array  # [m^3/s] external leakage of the rod sides (3,)


def _excavator_valves(
    params: MachineParams, state: ExcavatorState, spool: Array, speed: Array, regulator: str
) -> _Valves:
    """Pump, regulator, sections, hoses and leakage at ``state``'s pressures for ``spool`` and
    ``speed``: what the step linearises and the right-hand side evaluates."""
    fl, cyl, lines, hw = params.fluid, params.cylinders, params.lines, params.ls
    x, jac = front.geometry(params, state.theta)
    v = jac * state.omega
    # hoses: the work lines carry the valve flows (ports solved from the piston-flow guess), the
    # return line what the rods do not store; LS from the guess, the LS line's own lag
    guess_a = state.p_a + hose_pressure_drop(fl, lines.work_lines_a, cyl.area_a * v)
    guess_b = state.p_b + hose_pressure_drop(fl, lines.work_lines_b, -cyl.area_b * v)
    p_ls = _excavator_ls(params, spool, state.p_sys, guess_a, guess_b)
    sup = _supply(hw, fl, lines.pump_line, state, speed, p_ls, regulator)
    p_gal = tank_gallery(params, sup.out.flow - jnp.sum((cyl.area_a - cyl.area_b) * v))
    extend, retract = flow_sharing.spool_opening(hw.sections, spool)
    a = _excavator_side(params, lines.work_lines_a, extend, retract, state.p_sys, state.p_a,
                        guess_a, p_ls, p_gal)  # fmt: skip
    b = _excavator_side(params, lines.work_lines_b, retract, extend, state.p_sys, state.p_b,
                        guess_b, p_ls, p_gal)  # fmt: skip
    q_ab, q_b_out, _ = cylinder.leakage(cyl, fl, state.p_a, state.p_b)
    q_bleed = hw.sections.ls_bleed * (p_ls - fl.p_tank)
    return _Valves(x, jac, v, p_ls, sup, p_gal, a, b, q_bleed, q_ab, q_b_out)


class _Transported(NamedTuple):
    """The flows [m^3/s] the ledger charges: a step's linearised ones, or the instant's."""

    pump: Array
    in_a: Array  # meter-in paths (3,)
    in_b: Array
    out_a: Array  # meter-out edges (3,)
    out_b: Array
    mu_a: Array  # make-up checks (3,)
    mu_b: Array
    relief: Array
    control: Array  # regulator control flow to case
    bleed: Array  # LS-line bleed


def _excavator_powers(
    params: MachineParams,
    shaft: Array,
    p_metering: Array,
    gauge: tuple[Array, Array, Array],
    va: _Valves,
    q: _Transported,
) -> dict[str, Array]:
    """Loss powers [W] for the flows ``q`` at gauge pressures ``gauge`` (gallery, cap and rod
    sides) with the metering edges fed from ``p_metering`` [Pa abs].

    Every line's drop is taken at the flow it carries, so each hose's loss is ``dp(q) q >= 0``,
    and each element the oil's drop in flow potential (:func:`fluid.flow_potential`), so the
    fluxes between the nodes telescope.
    """
    fl, lines = params.fluid, params.lines
    g_sys, g_a, g_b = gauge
    q_a, q_b = q.in_a - q.out_a, q.in_b - q.out_b
    dp_a = hose_pressure_drop(fl, lines.work_lines_a, q_a)
    dp_b = hose_pressure_drop(fl, lines.work_lines_b, q_b)
    dp_line = hose_pressure_drop(fl, lines.pump_line, q.pump)[0]
    q_tank = jnp.sum(q.out_a + q.out_b - q.mu_a - q.mu_b)
    g_gal = tank_gallery(params, q_tank) - fl.p_tank
    phi_sys, phi_a, phi_b = (flow_potential(fl, g) for g in gauge)
    phi_port_a = flow_potential(fl, g_a + dp_a)
    phi_port_b = flow_potential(fl, g_b + dp_b)
    phi_gal = flow_potential(fl, g_gal)
    phi_line = flow_potential(fl, g_sys + dp_line)
    phi_metering = flow_potential(fl, p_metering - fl.p_tank)
    phi_c_a = flow_potential(fl, va.a.p_c - fl.p_tank)
    phi_c_b = flow_potential(fl, va.b.p_c - fl.p_tank)
    metering = (phi_metering - phi_c_a) * q.in_a + (phi_metering - phi_c_b) * q.in_b
    through = (phi_sys - phi_port_a) * q.in_a + (phi_sys - phi_port_b) * q.in_b
    return {
        "input": shaft,
        "pump": shaft - phi_line * q.pump + phi_sys * q.control,
        "prv": phi_sys * q.relief,
        "valves": (
            jnp.sum(metering)
            + jnp.sum((phi_port_a - phi_gal) * q.out_a + (phi_port_b - phi_gal) * q.out_b)
            + jnp.sum((phi_gal - phi_a) * q.mu_a + (phi_gal - phi_b) * q.mu_b)
            + phi_sys * q.bleed
        ),
        "compensators": jnp.sum(through - metering),
        "hoses": (phi_line - phi_sys) * q.pump
        + jnp.sum((phi_port_a - phi_a) * q_a + (phi_port_b - phi_b) * q_b)
        + phi_gal * q_tank,
    }


def _excavator_step(
    params: MachineParams, state: ExcavatorState, command: Command, dt: float, regulator: str
) -> tuple[ExcavatorState, dict[str, Array]]:
    fl, cyl, hw = params.fluid, params.cylinders, params.ls
    p_t = fl.p_tank
    speed, spool, alpha_set = _lags(hw, params.drive, state, command, partial(lag_step, dt=dt))
    state = eqx.tree_at(lambda s: s.alpha_set, state, alpha_set)
    va = _excavator_valves(params, state, spool, speed, regulator)
    x, jac, v, p_ls, sup, p_gal, a, b, q_bleed, q_ab, q_b_out = va
    c_a, c_b = (c / dt for c in front.chamber_capacitances(params, x))
    c_sys = _excavator_gallery_capacitance(params) / dt
    g_ab = cyl.leak_internal

    def solve(sup, mu_a, mu_a_s, mu_b, mu_b_s, q_rel, g_rel, held_a=False, held_b=False):
        """Chambers affine in the gallery increment (arrowhead), then gallery and swash plate;
        a ``held`` chamber sits at vapour pressure and its cavity takes its balance."""
        f_a = a.meter_in - a.meter_out + mu_a - q_ab - cyl.area_a * v
        f_b = b.meter_in - b.meter_out + mu_b + q_ab - q_b_out + cyl.area_b * v
        m_a = c_a - a.in_dc + a.out_dc - mu_a_s + g_ab
        m_b = c_b - b.in_dc + b.out_dc - mu_b_s + g_ab + cyl.leak_external
        ch = cavitation.chamber_increments(
            m_a, m_b, g_ab, f_a - state.cavity_a / dt, f_b - state.cavity_b / dt, a.net_ds,
            b.net_ds, held_a, held_b, fl.p_vapour - state.p_a, fl.p_vapour - state.p_b,
        )  # fmt: skip
        flow_in = jnp.sum(a.meter_in + b.meter_in + a.in_dc * ch.alpha_a + b.in_dc * ch.alpha_b)
        slope_in = jnp.sum(a.in_ds + b.in_ds + a.in_dc * ch.beta_a + b.in_dc * ch.beta_b)
        sys_diag = c_sys - sup.out.dflow_dp + g_rel + sup.g_ctl + slope_in
        sys_rhs = sup.out.flow - flow_in - q_rel - sup.q_ctl - q_bleed
        d_sys, alpha_new, rate_new = _swash_solve(
            hw.pump, state.alpha, state.rate, sup, sys_diag, sys_rhs, dt
        )
        d_a, d_b = ch.alpha_a + ch.beta_a * d_sys, ch.alpha_b + ch.beta_b * d_sys
        shortfall_a = m_a * d_a - g_ab * d_b - f_a - a.net_ds * d_sys
        shortfall_b = m_b * d_b - g_ab * d_a - f_b - b.net_ds * d_sys
        return d_sys, d_a, d_b, alpha_new, rate_new, shortfall_a, shortfall_b

    mu_a, mu_a_s = valves.makeup_flow(params.makeup, p_gal, state.p_a)
    mu_b, mu_b_s = valves.makeup_flow(params.makeup, p_gal, state.p_b)
    d_sys, d_a, d_b, alpha_new, *_ = solve(sup, mu_a, mu_a_s, mu_b, mu_b_s, sup.q_rel, sup.g_rel)
    # check and relief valves and the regulator's branches switch hard: linearise them again
    # where the first solve landed
    sup = _supply(hw, fl, params.lines.pump_line, state, speed, p_ls, regulator,
                  (d_sys, alpha_new - state.alpha))  # fmt: skip
    mu_a, mu_a_s = valves.makeup_flow(params.makeup, p_gal, state.p_a + d_a)
    mu_b, mu_b_s = valves.makeup_flow(params.makeup, p_gal, state.p_b + d_b)
    q_rel, g_rel = valves.relief_flow(hw.relief, state.p_sys + d_sys)
    mu_a, mu_b, q_rel = mu_a - mu_a_s * d_a, mu_b - mu_b_s * d_b, q_rel - g_rel * d_sys
    linearised = (sup, mu_a, mu_a_s, mu_b, mu_b_s, q_rel, g_rel)
    _, d_a, d_b, *_ = solve(*linearised)
    # a chamber that solve still pulls below vapour pressure cavitates: hold it there
    held_a, held_b = state.p_a + d_a < fl.p_vapour, state.p_b + d_b < fl.p_vapour
    d_sys, d_a, d_b, alpha_new, rate_new, short_a, short_b = solve(*linearised, held_a, held_b)
    cavity_a = cavitation.cavity_volume(held_a, state.cavity_a, short_a, dt)
    cavity_b = cavitation.cavity_volume(held_b, state.cavity_b, short_b, dt)
    d_alpha = alpha_new - state.alpha
    # a held chamber sits at vapour pressure exactly (p + (p_v - p) rounds in float32)
    p_a = jnp.where(held_a, fl.p_vapour, state.p_a + d_a)
    p_b = jnp.where(held_b, fl.p_vapour, state.p_b + d_b)

    # the flows transported: the solve's linearisation, so each node balances; their powers at
    # mid-step gauge pressures
    q = _Transported(
        pump=sup.out.flow + sup.out.dflow_dp * d_sys + sup.q_alpha * d_alpha,
        in_a=a.meter_in + a.in_ds * d_sys + a.in_dc * d_a,
        in_b=b.meter_in + b.in_ds * d_sys + b.in_dc * d_b,
        out_a=a.meter_out + a.out_ds * d_sys + a.out_dc * d_a,
        out_b=b.meter_out + b.out_ds * d_sys + b.out_dc * d_b,
        mu_a=mu_a + mu_a_s * d_a, mu_b=mu_b + mu_b_s * d_b, relief=q_rel + g_rel * d_sys,
        control=sup.q_ctl + sup.g_ctl * d_sys, bleed=q_bleed,
    )  # fmt: skip
    gauge = (state.p_sys - p_t + 0.5 * d_sys, state.p_a - p_t + 0.5 * d_a,
             state.p_b - p_t + 0.5 * d_b)  # fmt: skip
    powers = _excavator_powers(params, sup.out.shaft_power, state.p_sys, gauge, va, q)
    moved = front.advance(params, state.theta, state.omega, state.z, p_a, p_b, dt, x, jac)
    new = ExcavatorState(
        theta=moved.theta, omega=moved.omega, p_a=p_a, p_b=p_b, p_sys=state.p_sys + d_sys,
        spool=spool, alpha=alpha_new, rate=rate_new, alpha_set=alpha_set, z=moved.z, speed=speed,
        cavity_a=cavity_a, cavity_b=cavity_b,
    )  # fmt: skip
    energies = {key: value * dt for key, value in powers.items()}
    energies["actuators"] = moved.actuators
    return new, energies


def _excavator_rhs(
    params: MachineParams, state: ExcavatorState, command: Command, regulator: str
) -> tuple[ExcavatorState, dict[str, Array]]:
    fl, cyl, hw = params.fluid, params.cylinders, params.ls
    p_t = fl.p_tank
    va = _excavator_valves(params, state, state.spool, state.speed, regulator)
    a, b, sup = va.a, va.b, va.sup
    mu_a, _ = valves.makeup_flow(params.makeup, va.p_gal, state.p_a)
    mu_b, _ = valves.makeup_flow(params.makeup, va.p_gal, state.p_b)
    q_rel, _ = valves.relief_flow(hw.relief, state.p_sys)
    f_a = a.meter_in - a.meter_out + mu_a - va.q_ab - cyl.area_a * va.v
    f_b = b.meter_in - b.meter_out + mu_b + va.q_ab - va.q_b_out + cyl.area_b * va.v
    f_sys = sup.out.flow - jnp.sum(a.meter_in + b.meter_in) - q_rel - sup.q_ctl - va.q_bleed
    c_a, c_b = front.chamber_capacitances(params, va.x)
    p_a_dot, cavity_a_dot = cavitation.chamber_rates(fl, state.p_a, state.cavity_a, f_a, c_a)
    p_b_dot, cavity_b_dot = cavitation.chamber_rates(fl, state.p_b, state.cavity_b, f_b, c_b)
    alpha_dot, rate_dot = swash_pump.plate_rates(hw.pump, state.alpha, state.rate, sup.torque)
    d_omega, z_dot, actuator_loss = front.rates(
        params, state.theta, state.omega, state.z, state.p_a, state.p_b
    )
    speed_dot, spool_dot, alpha_set_dot = _lags(hw, params.drive, state, command, lag_rate)
    derivative = ExcavatorState(
        theta=state.omega, omega=d_omega, p_a=p_a_dot, p_b=p_b_dot,
        p_sys=f_sys / _excavator_gallery_capacitance(params), spool=spool_dot, alpha=alpha_dot,
        rate=rate_dot, alpha_set=alpha_set_dot, z=z_dot, speed=speed_dot,
        cavity_a=cavity_a_dot, cavity_b=cavity_b_dot,
    )  # fmt: skip
    q = _Transported(
        pump=sup.out.flow, in_a=a.meter_in, in_b=b.meter_in, out_a=a.meter_out,
        out_b=b.meter_out, mu_a=mu_a, mu_b=mu_b, relief=q_rel, control=sup.q_ctl,
        bleed=va.q_bleed,
    )  # fmt: skip
    gauge = (state.p_sys - p_t, state.p_a - p_t, state.p_b - p_t)
    powers = _excavator_powers(params, sup.out.shaft_power, state.p_sys, gauge, va, q)
    powers["actuators"] = actuator_loss
    powers["tip_power"] = front.tip_power(params, state.theta, state.omega)
    return derivative, powers


def step(
    params: BenchParams | MachineParams,
    state: Any,
    command: Command,
    dt: float,
    regulator: str = "ls",
) -> tuple[Any, dict[str, Array]]:
    """Advance the plant (a rig or an excavator) by ``dt`` [s]; new state and energies [J]
    of the flows (changes of :func:`state_energies` are the integrator's, once per interval).

    ``regulator`` is ``"ls"`` (FC + PC spools) or ``"eh"`` (commanded displacement).
    """  # fmt: skip
    if isinstance(params, BenchParams):
        return _bench_step(params, state, command, dt, regulator)
    return _excavator_step(params, state, command, dt, regulator)


def rhs(
    params: MachineParams, state: ExcavatorState, command: Command, regulator: str = "ls"
) -> tuple[ExcavatorState, dict[str, Array]]:
    """Continuous-time right-hand side of an excavator: ``d state / dt`` and the loss powers [W].

    The same components as :func:`step`, each at the state's own pressures (the LS signal from
    the piston-flow ports, as the step takes it). The powers carry ``input``, every loss key and
    ``tip_power``; ``actuator_work`` and ``fluid_stored`` follow from :func:`mechanical_energy`
    and :func:`stored_energy`. For the adaptive reference solve (DESIGN.md section 3).
    """
    if isinstance(params, BenchParams):
        raise TypeError(
            "load_sensing.rhs: params must be MachineParams (an excavator); the seed 001 rig is "
            "checked against its measurements, not a reference solve"
        )
    return _excavator_rhs(params, state, command, regulator)


def stored_energy(params: BenchParams | MachineParams, state: Any) -> Array:
    """[J] elastic energy of the oil (and hose walls) in every node."""
    if isinstance(params, BenchParams):
        return _bench_stored_energy(params, state)
    fl = params.fluid
    return (
        compression_energy(fl, _excavator_gallery_capacitance(params), state.p_sys)
        + front.chamber_energy(params, state.theta, state.p_a, state.p_b)
        + cavitation.cavity_energy(fl, state.cavity_a + state.cavity_b)
    )


def state_energies(params: BenchParams | MachineParams, state: Any) -> dict[str, Array]:
    """[J] the state functions whose changes are ledger entries: ``fluid_stored`` and, on an
    excavator, ``actuator_work`` (mechanical energy with the tip load's potential; a rig's load
    valves take their work as a flow, in the step)."""
    if isinstance(params, BenchParams):
        return {"fluid_stored": stored_energy(params, state)}
    return {
        "actuator_work": front.work_potential(params, state.theta, state.omega),
        "fluid_stored": stored_energy(params, state),
    }


def mechanical_energy(params: MachineParams, state: ExcavatorState) -> Array:
    """[J] potential plus kinetic energy of the front."""
    return front.mechanical_energy(params, state.theta, state.omega)


def initial_state(params: BenchParams | MachineParams, theta: Array | None = None) -> Any:
    """At rest. A rig starts at tank pressure with the pump at full stroke; an excavator at
    joint angles ``theta`` holding its load, the pump and its EH set point destroked, the
    gallery at the margin above tank: the guess that :func:`excavator_env.rollout.settle`
    takes to the standby equilibrium."""
    if isinstance(params, BenchParams):
        return _bench_initial_state(params)
    p_a, p_b = front.holding_pressures(params, theta)
    zeros = jnp.zeros(3)
    return ExcavatorState(
        theta=theta, omega=zeros, p_a=p_a, p_b=p_b,
        p_sys=jnp.asarray(params.fluid.p_tank + params.ls.regulator.margin),
        spool=zeros, alpha=jnp.asarray(0.0), rate=jnp.asarray(0.0),
        alpha_set=jnp.asarray(0.0), z=zeros,
        speed=jnp.asarray(params.drive.speed_nominal), cavity_a=zeros, cavity_b=zeros,
    )  # fmt: skip


def _delivery(params: MachineParams, speed: Array, p_sys: Array, alpha: Array):
    """Delivered flow [m^3/s] and the delivery pressure at the pump [Pa abs], before its line."""
    fl, pump = params.fluid, params.ls.pump
    delivered = gear_pump(pump.hydraulics, fl, speed, p_sys, alpha / pump.alpha_max).flow
    return delivered, p_sys + hose_pressure_drop(fl, params.lines.pump_line, delivered)[0]


def outputs(params: BenchParams | MachineParams, state: Any) -> dict[str, Array]:
    """Measured signals (timeseries columns, SI)."""
    if isinstance(params, BenchParams):
        return _bench_outputs(params, state)
    fl, cyl, pump = params.fluid, params.cylinders, params.ls.pump
    x, jac = front.geometry(params, state.theta)
    v = jac * state.omega
    fraction = state.alpha / pump.alpha_max
    delivered, p_pump = _delivery(params, state.speed, state.p_sys, state.alpha)
    port_a = state.p_a + hose_pressure_drop(fl, params.lines.work_lines_a, cyl.area_a * v)
    port_b = state.p_b + hose_pressure_drop(fl, params.lines.work_lines_b, -cyl.area_b * v)
    return {
        "p_pump": p_pump,
        "p_ls": _excavator_ls(params, state.spool, state.p_sys, port_a, port_b),
        "q_pump": delivered,
        "alpha": fraction,
        "x": x,
        "v": v,
        "p_a": state.p_a,
        "p_b": state.p_b,
        "q_a": cyl.area_a * v,
        "spool": state.spool,
    }


class PumpSideState(NamedTuple):
    """State of the pump side for :func:`pump_side_rates` (absolute [Pa], [rad], [rad/s])."""

    p_sys: Array  # () pump gallery
    alpha: Array  # () swash angle
    rate: Array  # () swash rate
    alpha_set: Array  # () EH set point after its filter


def pump_side_rates(
    params: MachineParams,
    state: PumpSideState,
    displacement: Array,
    opening: Array,
    p_port: Array,
) -> PumpSideState:
    """Time derivatives of the EH pump side with the work ports held at ``p_port`` [Pa] (3,).

    The smooth continuous right-hand side that the margin loop sees, for controller design: the
    set-point filter (its rate limit left out), the swash plate's equation of motion (viscous
    friction only: Karnopp stick and the end stops are not smooth), the EH valve's angle loop and
    the gallery balance of the step above (pump, sections at their spool ``opening`` (3,),
    regulator control flow, relief, LS bleed). Post-compensated sections make each flow depend on
    the gallery only through ``p_sys - p_LS``, so the cylinders drop out at first order: their
    loads enter as the fixed ``p_port``.
    """
    fl, hw, lines = params.fluid, params.ls, params.lines
    pump, block = hw.pump, hw.sections
    p_ls = _ls_pressure(params, opening, state.p_sys, p_port)
    speed = jnp.asarray(params.drive.speed_nominal)
    sup = _supply(hw, fl, lines.pump_line, state, speed, p_ls, "eh")
    sections = flow_sharing.section_flow(
        block, opening, state.p_sys, p_ls, p_port, params.orifice.p_transition
    )
    q_bleed = block.ls_bleed * (p_ls - fl.p_tank)
    net = sup.out.flow - jnp.sum(sections.flow) - sup.q_rel - sup.q_ctl - q_bleed
    set_point = jnp.clip(displacement, 0.0, 1.0) * pump.alpha_max
    return PumpSideState(
        p_sys=net / _excavator_gallery_capacitance(params),
        alpha=state.rate,
        rate=(sup.torque - pump.friction.viscous * state.rate) / pump.inertia,
        alpha_set=(set_point - state.alpha_set) / hw.eh.time_constant,
    )


def pump_side_margin(
    params: MachineParams, state: PumpSideState, opening: Array, p_port: Array
) -> Array:
    """[Pa] the measured margin, delivery (after the pump line) minus LS pressure, as
    :func:`outputs` reports them."""
    speed = jnp.asarray(params.drive.speed_nominal)
    return _delivery(params, speed, state.p_sys, state.alpha)[1] - _ls_pressure(
        params, opening, state.p_sys, p_port
    )
