"""The ``proportional_margin`` pump law for the electro-hydraulic circuit, an ``init``/``update``
pair in the style of optax.

Displacement command ``u = clip(bias + (margin_set - (p_pump - p_LS)) / band, 0, 1)``: a purely
proportional margin loop on the measured delivery and LS pressures. Being proportional, it holds
the margin with a documented droop: at command ``u`` the margin sits ``(u - bias) * band`` below
its set point. The baselines' PID replaces it.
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


class ProportionalMarginState(NamedTuple):
    """The law is static; the state is empty so that every pump law has the same signature."""


def default_params(machine: MachineParams) -> ProportionalMarginParams:
    """The LS regulator's margin as set point [estimate for the rest]: the full command range over
    4 MPa of margin error (1 and 3 MPa chattered against a gallery that fills in milliseconds,
    sampled at 50 Hz) and a bias of 0.6, about the cycles' mean share of the pump's flow
    (8.8 of 13.6 l/min on jcb_micro), so the margin droops little where the cycles work."""
    return ProportionalMarginParams(margin=machine.ls.regulator.margin, band=4.0e6, bias=0.6)


def init(params: ProportionalMarginParams) -> ProportionalMarginState:
    return ProportionalMarginState()


def update(
    params: ProportionalMarginParams,
    state: ProportionalMarginState,
    p_pump: Array,
    p_ls: Array,
    dt: float,
) -> tuple[Array, ProportionalMarginState]:
    """Displacement command in [0, 1] from measured delivery and LS pressures [Pa]."""
    error = params.margin - (p_pump - p_ls)
    return jnp.clip(params.bias + error / params.band, 0.0, 1.0), state
