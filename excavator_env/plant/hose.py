"""Hose friction: Darcy-Weisbach with Churchill's friction factor and local losses (seed 004 2.2).

Churchill (1977) gives one C-infinity formula across laminar, transitional and turbulent flow
(physics.md section 6.1); it is evaluated in log space so that it neither overflows nor
underflows in float32.
"""

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import FluidParams, HoseParams
from excavator_env.plant.fluid import density, viscosity

_RE_FLOOR = 1e-3  # [-] keeps log(Re) finite at zero flow; lambda*Re is exactly 64 there anyway


def _lambda_times_re(re: Array, roughness: Array) -> Array:
    """Churchill's ``lambda * Re`` (64 in laminar flow), computed in logs."""
    re = jnp.maximum(re, _RE_FLOOR)
    log_re = jnp.log(re)
    inner = jnp.log(1.0 / ((7.0 / re) ** 0.9 + 0.27 * roughness))
    log_a = 16.0 * jnp.log(jnp.abs(2.457 * inner) + 1e-30)
    log_b = 16.0 * (jnp.log(37530.0) - log_re)
    log_apb = jnp.logaddexp(log_a, log_b)
    log_bracket = jnp.logaddexp(12.0 * jnp.log(8.0), 12.0 * log_re - 1.5 * log_apb)
    return 8.0 * jnp.exp(log_bracket / 12.0)


def hose_volume(hose: HoseParams) -> Array:
    """[m^3] oil volume inside each hose of a set."""
    return jnp.pi / 4.0 * hose.diameter**2 * hose.length


def hose_capacitance(fluid: FluidParams, hose: HoseParams) -> Array:
    """[m^3/Pa] capacitance of the oil in each hose, the wall's compliance in series with the oil's.

    ``1/beta_e = 1/beta_oil + 1/beta_wall`` (physics.md section 3.3, series compliance).
    """
    return hose_volume(hose) * (1.0 / fluid.bulk_modulus + 1.0 / hose.wall_modulus)


def hose_pressure_drop(fluid: FluidParams, hose: HoseParams, q: Array) -> Array:
    """[Pa] pressure drop along a hose for flow ``q`` [m^3/s]; odd in ``q``.

    ``dp = (lambda L/d + zeta) rho v|v| / 2`` with ``v = 4q/(pi d^2)``. Written as
    ``(lambda Re) mu L v / (2 d^2) + zeta rho v|v|/2``: the laminar limit is Hagen-Poiseuille.
    """
    rho, mu = density(fluid), viscosity(fluid)
    area = jnp.pi / 4.0 * hose.diameter**2
    v = q / area
    re = jnp.abs(v) * hose.diameter * rho / mu
    friction = _lambda_times_re(re, hose.roughness) * mu * hose.length * v
    friction = friction / (2.0 * hose.diameter**2)
    local = hose.zeta * 0.5 * rho * v * jnp.abs(v)
    return friction + local
