"""The pressure limiter of the electro-hydraulic pump laws: a ceiling on the displacement command
that closes over the band below an absolute delivery pressure, through a first-order filter.

``ceiling* = clip((p_limit - p_pump) / band, 0, 1)``, ``ceiling_k = ceiling_{k-1} + beta
(ceiling* - ceiling_{k-1})`` with ``beta = 1 - exp(-dt / filter_time)``. Against a stalled
actuator the margin cannot be met and a margin law winds up to full stroke behind the pump's
hydraulic cut-off; the limiter keeps the command off it, so that the cut-off stays a back-up.
Why the filter: against a dead-headed gallery the delivery pressure answers a command change
within one sample with a slope ``S`` of tens of MPa per unit command, and an unfiltered ceiling
chatters between its limits every other sample (seen at the stalls of ``casoli_table3``, where
the energies then depended on the step size). Filtered, the loop is stable while
``beta (1 + S / band) < 2``: 0.2 s at 50 Hz holds up to ``S`` = 40 MPa per unit command.
"""

import equinox as eqx
from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import MachineParams


class PressureLimitParams(eqx.Module):
    pressure_limit: float  # [Pa] absolute delivery pressure at which the ceiling reaches zero
    band: float  # [Pa] pressure below the limit over which the ceiling closes
    filter_time: float  # [s] time constant of the ceiling's filter


def default_params(machine: MachineParams) -> PressureLimitParams:
    """Closing over the 2 MPa below the EH pump's hydraulic cut-off [estimate: the cut-off's own
    gradient is 1 MPa, so the limiter acts first], filtered over 0.2 s (see above)."""
    return PressureLimitParams(
        pressure_limit=machine.fluid.p_tank + machine.ls.eh.cutoff, band=2.0e6, filter_time=0.2
    )


def init() -> Array:
    """The ceiling starts open."""
    return jnp.asarray(1.0)


def update(params: PressureLimitParams, ceiling: Array, p_pump: Array, dt: float) -> Array:
    """The ceiling [-] for this interval from the measured delivery pressure [Pa abs]."""
    target = jnp.clip((params.pressure_limit - p_pump) / params.band, 0.0, 1.0)
    beta = 1.0 - jnp.exp(-dt / params.filter_time)
    return ceiling + beta * (target - ceiling)
