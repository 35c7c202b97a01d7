"""Hose friction: Darcy-Weisbach with Churchill's friction factor and local losses (seed 004 2.2).

Churchill (1977) gives one C-infinity formula across laminar, transitional and turbulent flow
(physics.md section 6.1); it is evaluated in log space so that it neither overflows nor
underflows in float32.
"""

from collections.abc import Callable

import jax
from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import FluidParams, HoseParams
from excavator_env.plant.fluid import density, viscosity

_RE_FLOOR = 1e-3  # [-] keeps log(Re) finite at zero flow; lambda*Re is exactly 64 there anyway
# a monotone residual of slope >= 1 whose curvature is the hose's: from the piston-flow guess (the
# last step's flow), one Newton step leaves a balance error second order in the flow's change over
# a step; every loss is then taken at the flow this port gives, so the ledger closes either way
# (tests/plant/test_hose.py). Three steps reach float32 resolution and cost the whole plant 1.65 x
# at 1,024 envs; they moved the ledger by 0.05 of DESIGN.md's convergence bound (session 18 note)
PORT_ITERATIONS = 1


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


def hose_drop_and_slope(fluid: FluidParams, hose: HoseParams, q: Array) -> tuple[Array, Array]:
    """[Pa] :func:`hose_pressure_drop` at flow ``q`` and its slope [Pa s/m^3] (>= 0)."""
    return jax.jvp(lambda flow: hose_pressure_drop(fluid, hose, flow), (q,), (jnp.ones_like(q),))


def port_pressure(
    fluid: FluidParams,
    hose: HoseParams,
    p_chamber: Array,
    net_flow: Callable[[Array], tuple[Array, Array]],
    guess: Array,
    iterations: int = PORT_ITERATIONS,
) -> tuple[Array, Array]:
    """[Pa] valve-port pressure of a work line, and the hose's slope [Pa s/m^3] there.

    The line's oil is lumped with its chamber, so the hose resistance carries what the valve
    sends, ``q(p)`` (``net_flow(p) -> (q, dq/dp)``, into the line, falling with ``p``):
    ``p = p_ch + dp(q(p))``, solved by ``iterations`` Newton steps from ``guess``. Its
    residual's slope is at least 1.
    """
    port = guess
    for _ in range(iterations):
        q, q_slope = net_flow(port)
        drop, drop_slope = hose_drop_and_slope(fluid, hose, q)
        port = port - (port - p_chamber - drop) / (1.0 - drop_slope * q_slope)
    return port, hose_drop_and_slope(fluid, hose, net_flow(port)[0])[1]
