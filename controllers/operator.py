"""The cycle-tracking operator: position feedback from reference strokes to spool commands.

Seed 004 drove its machine with "a simple position feedback controller". This one is a PI law on
the stroke error with velocity feed-forward and spool-overlap compensation, a pure ``init`` /
``update`` pair in the style of optax:

``u = K_ff v_ref + K_p e + K_i int(e) dt``, then ``spool = u + deadband * tanh(u / width)``.

The feed-forward gain is the orifice law inverted at the PAV margin: the opening that passes
``A v_ref`` at a drop of ``margin``; it differs for extension (cap side fed) and retraction.
"""

from typing import NamedTuple

import equinox as eqx
from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import MachineParams


class OperatorParams(eqx.Module):
    """Gains of the operator, per actuator, shape (3,)."""

    gain: Array  # [1/m] spool command per metre of stroke error
    integral_gain: Array  # [1/(m s)]
    feedforward_extend: Array  # [s/m] spool command per m/s of extension
    feedforward_retract: Array  # [s/m] spool command per m/s of retraction
    deadband: Array  # [-] spool overlap to jump across
    deadband_width: float  # [-] smoothing of the overlap compensation
    integral_limit: float  # [m s] anti-windup bound of the integrated error


class OperatorState(NamedTuple):
    integral: Array  # [m s] integrated stroke error, shape (3,)


def default_params(machine: MachineParams, circuit: str = "open_centre") -> OperatorParams:
    """Operator gains for a machine on a circuit: feed-forward from its valve and cylinder data.

    On ``open_centre`` the metering edges see the PAV margin; on the flow-sharing circuits
    (``load_sensing``, ``electro_hydraulic``) the pump margin less the compensator's spring.
    """
    cyl = machine.cylinders
    if circuit == "open_centre":
        sp = machine.spools
        deadband = sp.deadband
        # the first edge to open is the tank edge: overrunning loads move from there on
        first_edge = sp.deadband - sp.meter_out_lead
        flow_per_opening = sp.kv_pa * jnp.sqrt(machine.pav.margin)  # [m^3/s] fully open
    else:
        block, margin = machine.ls.sections, machine.ls.regulator.margin
        deadband = first_edge = block.deadband
        drop = margin - block.preload - 0.5 * block.gradient
        flow_per_opening = block.kv_meter * jnp.sqrt(drop)
    open_range = 1.0 - deadband
    # full spool at 25 mm of error on the micro class (tuned on tracking, not energy). A larger
    # machine keeps the loop's crossover (gain x full-spool speed, ~2 rad/s) with gain / scale^2,
    # as its full-spool speeds grow about so: at gain / scale, casoli_9t's boom hunted on lowering
    gain = 40.0 / machine.duty.length_scale**2  # [1/m]
    return OperatorParams(
        gain=jnp.full(3, gain),
        integral_gain=jnp.full(3, gain),  # [1/(m s)]
        feedforward_extend=open_range * cyl.area_a / flow_per_opening,
        feedforward_retract=open_range * cyl.area_b / flow_per_opening,
        deadband=first_edge,
        deadband_width=0.02,
        integral_limit=0.01,
    )


def init(params: OperatorParams) -> OperatorState:
    """Zero integrated error."""
    return OperatorState(integral=jnp.zeros_like(params.gain))


def update(
    params: OperatorParams,
    state: OperatorState,
    stroke: Array,
    stroke_ref: Array,
    velocity_ref: Array,
    dt: float,
) -> tuple[Array, OperatorState]:
    """Spool commands in [-1, 1], shape (3,), from strokes and references [m], [m/s]."""
    error = stroke_ref - stroke
    integral = jnp.clip(state.integral + error * dt, -params.integral_limit, params.integral_limit)
    feedforward = jnp.where(
        velocity_ref >= 0.0,
        params.feedforward_extend * velocity_ref,
        params.feedforward_retract * velocity_ref,
    )
    u = feedforward + params.gain * error + params.integral_gain * integral
    # the overlap is jumped only while the reference moves: holding a pose, the operator leaves
    # the lever in its overlap (a hold deadzone) instead of hunting across it
    moving = velocity_ref != 0.0
    spool = u + jnp.where(moving, params.deadband * jnp.tanh(u / params.deadband_width), 0.0)
    return jnp.clip(spool, -1.0, 1.0), OperatorState(integral=integral)
