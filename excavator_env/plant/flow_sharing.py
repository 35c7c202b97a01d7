"""Post-compensated flow-sharing sections (Walvoil DPX type; seeds 000/001, physics.md 1.6).

Each section meters from the pump gallery into an intermediate chamber; a local compensator
downstream throttles to the work port. Its spool balances the intermediate pressure against the
LS pressure plus its spring, ``p_c = p_LS + preload + gradient (1 - opening)``, so every metering
edge sees nearly the same drop ``p_P - p_LS``: flow follows spool opening whatever the load, and
when the pump cannot hold its margin all sections slow in the same proportion. The compensator
is quasi-static (its spool settles within milliseconds); its opening is found by a short
fixed-point iteration on the spring balance and the two orifice laws.
"""

from typing import NamedTuple

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import FlowSharingParams
from excavator_env.plant.orifice import orifice_flow
from excavator_env.plant.smooth import ramp01

_FIXED_POINT_ITERATIONS = 3  # the spring gradient is a small share of the drop: contracts fast
_FLOW_FLOOR = 1e-12  # [m^3/s] a shut compensator's unit flow, so its opening stays finite
_KV_FLOOR = 1e-30  # [m^3/(s sqrt(Pa))] a shut spool, whose series flow is zero anyway


class SectionFlow(NamedTuple):
    flow: Array  # [m^3/s] through metering edge and compensator into the work port
    p_intermediate: Array  # [Pa] between metering edge and compensator
    opening: Array  # [-] compensator opening


def spool_opening(block: FlowSharingParams, position: Array) -> tuple[Array, Array]:
    """Relative openings of the P->port edge for extension and retraction (> 0 extends)."""
    span = 1.0 - block.deadband
    return ramp01((position - block.deadband) / span), ramp01((-position - block.deadband) / span)


def section_flow(
    block: FlowSharingParams,
    opening: Array,
    p_pump: Array,
    p_ls: Array,
    p_port: Array,
    p_transition: float,
) -> SectionFlow:
    """Flow of each section for its spool ``opening`` [-] (shape (n,)) at the given pressures.

    Regulating compensator: ``Q = K_m a f(p_P - p_c) = K_c o f(p_c - p_port)`` with the spring
    balance for ``p_c`` and ``f`` the orifice law of seed 004 eq. 1; fully open (``o = 1``), the two
    edges act in series. A load check keeps flow from running back (drops clamped at zero).
    """
    km = block.kv_meter * opening
    kc = block.kv_compensator

    def orifice(kv, dp):
        return orifice_flow(kv, jnp.maximum(dp, 0.0), p_transition)[0]

    p_c = p_ls + block.preload + 0.5 * block.gradient
    o = jnp.full_like(p_port, 0.5)
    for _ in range(_FIXED_POINT_ITERATIONS):
        q = orifice(km, p_pump - p_c)
        o = jnp.clip(q / jnp.maximum(orifice(kc, p_c - p_port), _FLOW_FLOOR), 0.0, 1.0)
        p_c = p_ls + block.preload + block.gradient * (1.0 - o)
    regulating = o < 1.0
    q_reg = orifice(km, p_pump - p_c)
    # fully open: metering edge and open compensator in series, p_c between them
    series = km * kc / jnp.sqrt(km**2 + kc**2)
    q_open = orifice(series, p_pump - p_port)
    p_c_open = p_pump - (q_open / jnp.maximum(km, _KV_FLOOR)) ** 2
    return SectionFlow(
        flow=jnp.where(regulating, q_reg, q_open),
        p_intermediate=jnp.where(regulating, p_c, jnp.maximum(p_c_open, p_port)),
        opening=o,
    )
