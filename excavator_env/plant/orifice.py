"""Turbulent orifice with Ellman & Piche's laminar polynomial (seed 004 eqs. 1-2)."""

from jax import Array
from jax import numpy as jnp


def kv_from_nominal(q_nominal: Array, dp_nominal: Array) -> Array:
    """[m^3/(s sqrt(Pa))] flow coefficient ``K_v = q_nom / sqrt(dp_nom)`` (seed 004 eq. 2)."""
    return q_nominal / jnp.sqrt(dp_nominal)


def orifice_flow(kv: Array, dp: Array, p_transition: float) -> tuple[Array, Array]:
    """Flow through an orifice and its derivative with respect to ``dp``.

    Seed 004 eq. 1: ``q = K_v sgn(dp) sqrt|dp|`` above ``p_tr``, and
    ``q = K_v dp / (2 sqrt(p_tr)) (3 - |dp| / p_tr)`` below; value and slope are continuous.

    Args:
        kv: [m^3/(s sqrt(Pa))] effective flow coefficient (>= 0).
        dp: [Pa] pressure drop, upstream minus downstream.
        p_transition: [Pa] transition pressure.

    Returns:
        ``(q, dq/ddp)`` in [m^3/s] and [m^3/(s Pa)].
    """
    adp = jnp.abs(dp)
    sqrt_tr = jnp.sqrt(p_transition)
    laminar = adp <= p_transition
    safe = jnp.maximum(adp, p_transition)
    q_turb = jnp.sign(dp) * jnp.sqrt(safe)
    g_turb = 0.5 / jnp.sqrt(safe)
    q_lam = dp / (2.0 * sqrt_tr) * (3.0 - adp / p_transition)
    g_lam = (3.0 - 2.0 * adp / p_transition) / (2.0 * sqrt_tr)
    q = jnp.where(laminar, q_lam, q_turb)
    g = jnp.where(laminar, g_lam, g_turb)
    return kv * q, kv * g
