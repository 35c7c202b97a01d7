"""Pieces every circuit shares: rate-limited first-order lags of spools, drives and set points."""

from jax import Array
from jax import numpy as jnp


def lag_rate(target: Array, value: Array, time_constant: Array, rate: Array) -> Array:
    """Continuous rate-limited first-order lag ``clip((target - value) / tau, -rate, rate)``."""
    return jnp.clip((target - value) / time_constant, -rate, rate)


def lag_step(target: Array, value: Array, time_constant: Array, rate: Array, dt: float) -> Array:
    """Exact exponential lag over ``dt``, then the rate limit."""
    delta = (target - value) * -jnp.expm1(-dt / time_constant)
    return value + jnp.clip(delta, -rate * dt, rate * dt)
