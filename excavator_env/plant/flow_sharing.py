"""Post-compensated flow-sharing sections (Walvoil DPX type; seeds 000/001, physics.md 1.6).

Each section meters from the pump gallery into an intermediate chamber; a local compensator
downstream throttles to the work port. The LS line takes the highest intermediate pressure (a
shuttle chain), so the section with the highest load, the *main* section, reports its own
intermediate chamber and its compensator stands fully open [S:000 section 4.2]. Every other
compensator's spool balances its intermediate pressure and a light spring that holds it open
against the LS pressure, ``p_c = p_LS - preload - gradient (1 - opening)``: every metering edge
sees nearly the drop ``p_P - p_LS``, so flow follows spool opening whatever the load, and when the
pump cannot hold its margin all sections slow in the same proportion. The compensator is
quasi-static (its spool settles within milliseconds); its opening is found by a short fixed-point
iteration on the spring balance and the two orifice laws.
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
LS_FADE = 0.05  # [-] spool opening over which a section's LS signal fades in


class SectionFlow(NamedTuple):
    flow: Array  # [m^3/s] through metering edge and compensator into the work port
    p_intermediate: Array  # [Pa] between metering edge and compensator
    opening: Array  # [-] compensator opening


def spool_opening(block: FlowSharingParams, position: Array) -> tuple[Array, Array]:
    """Relative openings of the P->port edge for extension and retraction (> 0 extends)."""
    span = 1.0 - block.deadband
    return ramp01((position - block.deadband) / span), ramp01((-position - block.deadband) / span)


def _orifice(kv: Array, dp: Array, p_transition: float) -> Array:
    """Orifice flow with the load check: no flow runs back (drop clamped at zero)."""
    return orifice_flow(kv, jnp.maximum(dp, 0.0), p_transition)[0]


def _open_path(
    block: FlowSharingParams, opening: Array, p_pump: Array, p_port: Array, p_transition: float
) -> tuple[Array, Array]:
    """Flow [m^3/s] and intermediate pressure [Pa] with the compensator fully open: metering
    edge and compensator in series (turbulent law for the split of the drop)."""
    km = block.kv_meter * opening
    kc = block.kv_compensator
    series = km * kc / jnp.sqrt(km**2 + kc**2)
    q_open = _orifice(series, p_pump - p_port, p_transition)
    p_c_open = p_pump - (q_open / jnp.maximum(km, _KV_FLOOR)) ** 2
    return q_open, jnp.maximum(p_c_open, p_port)


def ls_signal(
    block: FlowSharingParams,
    opening: Array,
    p_pump: Array,
    p_port: Array,
    p_tank: float,
    p_transition: float,
) -> Array:
    """[Pa] LS pressure: the highest intermediate chamber among the active paths (tank with
    every spool closed), each path of ``opening`` (n,) feeding ``p_port`` (n,).

    The main section's compensator stands open, so its intermediate pressure is the series one;
    the others hold theirs below it. A path's signal fades in over its first ``LS_FADE`` of
    opening, so the signal is continuous as a spool leaves its overlap.
    """
    p_c = _open_path(block, opening, p_pump, p_port, p_transition)[1]
    weight = ramp01(opening / LS_FADE)
    return jnp.max(p_tank + weight * (p_c - p_tank))


def passive_slopes(d_supply: Array, d_port: Array) -> tuple[Array, Array]:
    """A section's flow slopes [m^3/(s Pa)] with a passive path's signs: its flow cannot fall as
    its supply rises, nor rise with its port. Near zero drops with ``p_LS`` above the supply, the
    compensator's short fixed point does not converge and, differentiated through, can give
    either slope the wrong sign; a linearly-implicit step fed that slope has an indefinite
    chamber row (a random jcb_micro EH episode: the gallery fell 6.8 MPa in one 2 ms step)."""
    return jnp.maximum(d_supply, 0.0), jnp.minimum(d_port, 0.0)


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
    balance for ``p_c`` and ``f`` the orifice law of seed 004 eq. 1; fully open (``o = 1``, the
    main section's), the two edges act in series. ``p_ls`` [Pa] is :func:`ls_signal`'s.
    """
    km = block.kv_meter * opening
    kc = block.kv_compensator
    p_c = p_ls - block.preload - 0.5 * block.gradient
    o = jnp.full_like(p_port, 0.5)
    for _ in range(_FIXED_POINT_ITERATIONS):
        q = _orifice(km, p_pump - p_c, p_transition)
        o = jnp.clip(q / jnp.maximum(_orifice(kc, p_c - p_port, p_transition), _FLOW_FLOOR), 0, 1)
        p_c = p_ls - block.preload - block.gradient * (1.0 - o)
    # a regulating compensator holds its chamber above the open path's, so it passes less than
    # the open path; an open one passes the open path's flow, less than any spring target
    # allows: the flow is the smaller, continuous where the main section sits, at the switch
    q_reg = _orifice(km, p_pump - p_c, p_transition)
    q_open, p_c_open = _open_path(block, opening, p_pump, p_port, p_transition)
    return SectionFlow(
        flow=jnp.minimum(q_reg, q_open),
        p_intermediate=jnp.maximum(p_c, p_c_open),
        opening=jnp.where(q_reg < q_open, o, 1.0),
    )
