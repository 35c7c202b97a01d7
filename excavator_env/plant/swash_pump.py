"""Variable axial piston pump, grey box: swash plate, control piston and regulators.

* Rotating group: the McCandlish-Dorey losses of :func:`excavator_env.plant.pump.gear_pump` on the
  full displacement, delivery ``x D omega / (2 pi)`` at displacement fraction ``x = alpha /
  alpha_max`` (seed 000 eqs. 2, 5, 6 with physics.md 6.2 for the maps the seed does not publish).
* Swash plate: ``J d2alpha/dt2 = T_pressure + T_spring - T_actuator - T_friction`` (seed 003 eqs.
  4-5); the mean pressure torque of the delivery-side pistons is seed 003 eqs. 6-9 averaged over
  half a revolution, piston inertia and viscous terms neglected (they are small and average out);
  Karnopp friction (seed 003 eq. 11, Table 1), its viscous term replacing seed 000's ``c``.
* Control piston: pressurised through a three-way regulator spool with an underlap; its pressure
  is quasi-static, the two edges' divider ``p_act = p_D a_in^2 / (a_in^2 + a_out^2)`` (its chamber
  fills in well under a millisecond, below the 2 ms step).
* Regulators: hydromechanical FC + PC (seeds 000/002) or an electro-hydraulic valve closed on the
  swash angle; both give the regulator spool's travel ``x`` (> 0 destrokes).
"""

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import (
    EhActuatorParams,
    KarnoppParams,
    LsRegulatorParams,
    SwashPumpParams,
)

_ROOT_FLOOR = 1.0  # [Pa] keeps d sqrt(p)/dp finite at zero delivery pressure
# [s] the continuous form's end stops: a stiff, critically damped contact of this time constant,
# whose penetration under the largest control torque stays below 1e-4 rad; the fixed step's
# inelastic clip is its limit. A hard switch at the stop would need the solver to place a step
# at the crossing to within rounding (Zeno chatter in a limit cycle at the stop).
STOP_CONTACT_TIME = 1e-5


def pressure_torque(pump: SwashPumpParams, p_gauge: Array, alpha: Array) -> tuple[Array, Array]:
    """[N m] mean torque of the pressurised pistons on the plate (> 0 strokes), and d/dp.

    Seed 003 eqs. 6-9 with ``F_p = -p A_p``, lever ``b = (R sin(theta) - e + a sin(alpha)) /
    cos(alpha)``, averaged over the delivery half of a revolution:
    ``T = -p N A_p (2 R - pi e + pi a sin(alpha)) / (2 pi cos^2(alpha))``.
    """
    lever = 2.0 * pump.pitch_radius - jnp.pi * pump.pivot_offset
    lever = lever + jnp.pi * pump.swash_offset * jnp.sin(alpha)
    per_pa = -pump.n_pistons * pump.piston_area * lever / (2.0 * jnp.pi * jnp.cos(alpha) ** 2)
    return per_pa * p_gauge, per_pa


def spring_torque(pump: SwashPumpParams, alpha: Array) -> Array:
    """[N m] return spring torque (> 0 strokes), linear in the swash angle."""
    share = alpha / pump.alpha_max
    return pump.spring_torque_zero + (pump.spring_torque_full - pump.spring_torque_zero) * share


def control_fraction(pump: SwashPumpParams, travel: Array) -> tuple[Array, Array]:
    """Control-piston pressure as a fraction of delivery pressure, and its slope d/d travel.

    Three-way spool with underlap ``u``: the inlet edge opens ``(x + u) / (1 + u)``, the vent
    edge ``(u - x) / (1 + u)``; the quasi-static divider of two turbulent edges in series.
    """
    u = pump.underlap
    a_in = jnp.clip((travel + u) / (1.0 + u), 0.0, 1.0)
    a_out = jnp.clip((u - travel) / (1.0 + u), 0.0, 1.0)
    total = a_in**2 + a_out**2
    fraction = a_in**2 / total
    inside = (travel > -u) & (travel < u)
    # d/dx of a_in^2 / (a_in^2 + a_out^2) with da_in/dx = -da_out/dx = 1 / (1 + u)
    slope = 2.0 * a_in * a_out * (a_in + a_out) / (total**2 * (1.0 + u))
    return fraction, jnp.where(inside, slope, 0.0)


def control_flow(pump: SwashPumpParams, travel: Array, p_gauge: Array) -> tuple[Array, Array]:
    """[m^3/s] steady flow from delivery to case through both regulator edges, and d/dp."""
    u = pump.underlap
    a_in = jnp.clip((travel + u) / (1.0 + u), 0.0, 1.0)
    a_out = jnp.clip((u - travel) / (1.0 + u), 0.0, 1.0)
    # two orifices in series: q = K sqrt(dp) with 1/K^2 = 1/K_in^2 + 1/K_out^2
    # with an underlap the two edges are never shut together, so the sum is never zero
    kv = pump.control_kv * a_in * a_out / jnp.sqrt(a_in**2 + a_out**2)
    root = jnp.sqrt(jnp.maximum(p_gauge, 0.0) + _ROOT_FLOOR)
    return kv * root, 0.5 * kv / root


def ls_travel(reg: LsRegulatorParams, p_gauge: Array, p_margin: Array) -> tuple[Array, Array]:
    """Regulator spool travel of FC and PC in series (either destrokes), and d/d(delivery).

    FC: ``(p_D - p_LS - margin) / gradient``; PC: ``(p_D - cutoff) / gradient``.
    """
    fc = (p_margin - reg.margin) / reg.margin_gradient
    pc = (p_gauge - reg.cutoff) / reg.cutoff_gradient
    by_pc = pc > fc
    slope = jnp.where(by_pc, 1.0 / reg.cutoff_gradient, 1.0 / reg.margin_gradient)
    return jnp.maximum(fc, pc), slope


def eh_travel(
    eh: EhActuatorParams, p_gauge: Array, alpha: Array, alpha_set: Array
) -> tuple[Array, Array, Array]:
    """Valve travel of the electro-hydraulic loop (angle error), capped by the pressure cut-off;
    its slopes d/d(delivery) and d/d(alpha)."""
    loop = (alpha - alpha_set) / eh.angle_band
    pc = (p_gauge - eh.cutoff) / eh.cutoff_gradient
    by_pc = pc > loop
    return (
        jnp.maximum(loop, pc),
        jnp.where(by_pc, 1.0 / eh.cutoff_gradient, 0.0),
        jnp.where(by_pc, 0.0, 1.0 / eh.angle_band),
    )


def karnopp_slip_torque(fr: KarnoppParams, rate: Array, direction: Array) -> Array:
    """[N m] Coulomb-Stribeck part of the sliding friction, acting along ``direction`` (+-1).

    Seed 003 eq. 11, slip branch without its viscous term ``C alpha_dot`` (the step treats that
    implicitly): ``(T_c + (T_Smax - T_c) exp(-C_v |alpha_dot|)) sign``.
    """
    return (
        fr.coulomb + (fr.static - fr.coulomb) * jnp.exp(-fr.stribeck * jnp.abs(rate))
    ) * direction


def plate_rates(
    pump: SwashPumpParams, alpha: Array, rate: Array, torque: Array
) -> tuple[Array, Array]:
    """Continuous ``d alpha/dt`` [rad/s] and ``d rate/dt`` [rad/s^2] of the swash plate under the
    net ``torque`` [N m] (pressure, spring and control piston; > 0 strokes).

    The fixed step's equation of motion (seed 003 eqs. 4-5, 11) with its two switches in their
    regularised continuous forms, which an adaptive solver can integrate: Karnopp's stick band
    becomes a Coulomb-Stribeck torque that fades in as ``tanh(rate / stick_rate)`` (a stuck plate
    creeps below ``stick_rate``), and the end stops at 0 and ``alpha_max`` a contact of time
    constant ``STOP_CONTACT_TIME``. A stuck plate pressed against its break-away, or one in a
    limit cycle at a stop, makes the hard switches chatter at a single instant.
    """
    fr = pump.friction
    friction = fr.viscous * rate + karnopp_slip_torque(fr, rate, jnp.tanh(rate / fr.stick_rate))
    beyond = jnp.minimum(alpha, 0.0) + jnp.maximum(alpha - pump.alpha_max, 0.0)
    contact = -(beyond / STOP_CONTACT_TIME + jnp.where(beyond != 0.0, 2.0 * rate, 0.0))
    return rate, (torque - friction) / pump.inertia + contact / STOP_CONTACT_TIME
