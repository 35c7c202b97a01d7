"""Danfoss PVG 32 group in its open-centre form (seed 004 section 2.3; DESIGN.md section 5).

* Basic modules (PVB): four metering edges per section (P->A, P->B, A->T, B->T) whose relative
  openings are linear in spool travel beyond the overlap, with ``K_v`` per edge from seed 004
  Table 2, plus a laminar clearance leakage on every edge.
* LS signal: each section passes the pressure of its working port once its spool is past the
  overlap; the highest is selected.
* Pump-side module (PVP, open centre): the pressure adjustment spool (PAV) bypasses pump flow to
  tank to hold system pressure a spring margin above the highest LS pressure.
* Relief valves: direct-acting, with a linear override above cracking.
* Make-up check valves feed a chamber from the tank gallery when it would cavitate.
"""

from typing import NamedTuple

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import (
    MakeupParams,
    OrificeParams,
    PavParams,
    ReliefParams,
    SpoolValveParams,
)
from excavator_env.plant.orifice import orifice_flow
from excavator_env.plant.smooth import ramp01, smooth_relu, smooth_relu_slope


class EdgeOpenings(NamedTuple):
    pa: Array  # [-] P->A relative opening, shape (3,)
    pb: Array  # [-] P->B
    at: Array  # [-] A->T
    bt: Array  # [-] B->T


def edge_openings(spools: SpoolValveParams, position: Array) -> EdgeOpenings:
    """Relative openings of the four edges for normalised spool positions (> 0 extends).

    Every edge opens linearly over the same travel; the tank edges start ``meter_out_lead``
    earlier, as load-holding spools are cut so that the return never throttles the inlet.
    """
    span = 1.0 - spools.deadband
    lead = spools.meter_out_lead
    extend = ramp01((position - spools.deadband) / span)
    retract = ramp01((-position - spools.deadband) / span)
    extend_out = ramp01((position - spools.deadband + lead) / span)
    retract_out = ramp01((-position - spools.deadband + lead) / span)
    return EdgeOpenings(pa=extend, pb=retract, at=retract_out, bt=extend_out)


def edge_flow(
    kv: Array, opening: Array, leak: Array, dp: Array, orifice: OrificeParams
) -> tuple[Array, Array]:
    """Flow [m^3/s] and its slope [m^3/(s Pa)] through one metering edge incl. its leakage."""
    q, g = orifice_flow(kv * opening, dp, orifice.p_transition)
    return q + leak * dp, g + leak


def ls_pressure(
    spools: SpoolValveParams, position: Array, p_port_a: Array, p_port_b: Array, p_tank: Array
) -> Array:
    """[Pa] highest active load pressure for the PAV (tank pressure with all spools neutral)."""
    width = spools.ls_smoothing
    active_a = ramp01((position - spools.deadband) / width)
    active_b = ramp01((-position - spools.deadband) / width)
    p_section = p_tank + active_a * (p_port_a - p_tank) + active_b * (p_port_b - p_tank)
    return jnp.maximum(jnp.max(p_section), p_tank)


def pav_target(pav: PavParams, p_sys: Array, p_ls: Array) -> tuple[Array, Array]:
    """Spring-balance opening of the PAV and its slope [1/Pa] w.r.t. system pressure."""
    raw = (p_sys - p_ls - pav.margin) / pav.gradient
    inside = (raw > 0.0) & (raw < 1.0)
    return ramp01(raw), jnp.where(inside, 1.0 / pav.gradient, 0.0)


def pav_flow(
    pav: PavParams, orifice: OrificeParams, opening: Array, dp: Array
) -> tuple[Array, Array, Array]:
    """PAV bypass flow [m^3/s], its slopes w.r.t. ``dp`` and w.r.t. the opening; saturated."""
    q_unit, g_unit = orifice_flow(pav.flow_coefficient, dp, orifice.p_transition)
    q = opening * q_unit
    saturated = q > pav.flow_max
    return (
        jnp.where(saturated, pav.flow_max, q),
        jnp.where(saturated, 0.0, opening * g_unit),
        jnp.where(saturated, 0.0, q_unit),
    )


def relief_flow(relief: ReliefParams, p: Array) -> tuple[Array, Array]:
    """Total flow [m^3/s] of all relief valves at pressure ``p`` and its slope [m^3/(s Pa)]."""
    over = p - relief.p_crack
    q = relief.conductance * smooth_relu(over, relief.smoothing)
    g = relief.conductance * smooth_relu_slope(over, relief.smoothing)
    return jnp.sum(q), jnp.sum(g)


def makeup_flow(makeup: MakeupParams, p_gallery: Array, p_chamber: Array) -> tuple[Array, Array]:
    """Check-valve flow [m^3/s] into a chamber and its slope w.r.t. the chamber pressure."""
    dp = p_gallery - p_chamber - makeup.p_crack
    q = makeup.conductance * smooth_relu(dp, makeup.smoothing)
    return q, -makeup.conductance * smooth_relu_slope(dp, makeup.smoothing)
