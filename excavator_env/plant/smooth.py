"""C^1 replacements for switches, so that gradients and implicit updates behave."""

from jax import Array
from jax import numpy as jnp


def smooth_relu(x: Array, width: float) -> Array:
    """``max(x, 0)`` with a quadratic corner over ``[-width, width]``; exactly 0 below it."""
    corner = (x + width) ** 2 / (4.0 * width)
    return jnp.where(x <= -width, 0.0, jnp.where(x >= width, x, corner))


def smooth_relu_slope(x: Array, width: float) -> Array:
    """Derivative of :func:`smooth_relu` with respect to ``x``."""
    return jnp.clip((x + width) / (2.0 * width), 0.0, 1.0)


def ramp01(x: Array) -> Array:
    """Clip to [0, 1]; used for openings, whose corners the orifice law already smooths."""
    return jnp.clip(x, 0.0, 1.0)
