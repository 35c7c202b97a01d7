"""The ``proportional_margin`` pump law for the electro-hydraulic circuit, an ``init``/``update``
pair in the style of optax.

Displacement target ``u* = clip(bias + (margin_set - (p_pump - p_LS)) / band, 0, u_max)``, a
proportional law on the measured delivery and LS pressures, reached through a first-order
command filter of time constant ``filter_time``. ``u_max = clip((p_limit - p_pump) /
limit_band, 0, 1)`` is the controller's pressure limiter: against a stalled actuator the margin
cannot be met, and without it the command winds up to full stroke behind the pump's hydraulic
cut-off and the plate races up when the stall ends. Being proportional, it holds the margin with a
documented droop: at command ``u`` the margin sits ``(u - bias) * band`` below its set point.

Why the filter: with the spools nearly shut the gallery fills within one control interval, so
the margin answers a command change within a sample with a slope ``S`` of tens of MPa per unit
command. The unfiltered law then swings between its limits every other sample (a period-2 limit
cycle: the loop gain ``S / band`` is far above 2). Filtered, the loop is stable while
``beta (1 + S / band) < 2`` with ``beta = 1 - exp(-dt / filter_time)``. The baselines' PID
replaces this law.
"""

from typing import NamedTuple

import equinox as eqx
from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import MachineParams


class ProportionalMarginParams(eqx.Module):
    margin: float  # [Pa] set point of delivery minus LS pressure
    band: float  # [Pa] margin error that moves the command over its whole range
    bias: float  # [-] command at zero margin error
    filter_time: float  # [s] time constant of the command filter
    pressure_limit: float  # [Pa] absolute delivery pressure at which the limiter zeroes the command
    limit_band: float  # [Pa] pressure below the limit over which the limiter acts


class ProportionalMarginState(NamedTuple):
    command: Array  # [-] filtered displacement command of the last interval


def default_params(machine: MachineParams) -> ProportionalMarginParams:
    """The LS regulator's margin as set point [estimate for the rest]: the full command range over
    4 MPa of margin error; a bias of 0.6, about the cycles' mean share of the pump's flow (8.8 of
    13.6 l/min on jcb_micro, 73 of 126 l/min on casoli_9t), so the margin droops little where the
    cycles work; a 0.2 s filter, stable for a margin slope up to ~40 MPa per unit command at 50 Hz
    (what a dead-headed jcb_micro gallery shows); the limiter closes over the 2 MPa below the
    hydraulic cut-off, so that the hydraulic cut-off stays a back-up."""
    return ProportionalMarginParams(
        margin=machine.ls.regulator.margin,
        band=4.0e6,
        bias=0.6,
        filter_time=0.2,
        pressure_limit=machine.fluid.p_tank + machine.ls.eh.cutoff,
        limit_band=2.0e6,
    )


def init(params: ProportionalMarginParams) -> ProportionalMarginState:
    """The filter starts at zero: the pump destroked, as an idling pump waits for demand."""
    return ProportionalMarginState(command=jnp.asarray(0.0))


def update(
    params: ProportionalMarginParams,
    state: ProportionalMarginState,
    p_pump: Array,
    p_ls: Array,
    dt: float,
) -> tuple[Array, ProportionalMarginState]:
    """Displacement command in [0, 1] from measured delivery and LS pressures [Pa]."""
    error = params.margin - (p_pump - p_ls)
    ceiling = jnp.clip((params.pressure_limit - p_pump) / params.limit_band, 0.0, 1.0)
    target = jnp.clip(params.bias + error / params.band, 0.0, ceiling)
    beta = 1.0 - jnp.exp(-dt / params.filter_time)
    command = state.command + beta * (target - state.command)
    return command, ProportionalMarginState(command=command)
