"""Double-acting cylinders: chamber volumes, piston force, leakage, LuGre friction, end stops.

Sign convention: stroke ``x`` from fully retracted, velocity ``v > 0`` extends; chamber A is the
cap side, B the rod side; flows are positive into a chamber.
"""

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import CylinderParams, FluidParams, LuGreParams
from excavator_env.plant.fluid import flow_potential
from excavator_env.plant.smooth import smooth_relu

_END_STOP_WIDTH = 1e-4  # [m] corner of the contact law; far below any stroke, well above zero


def chamber_volumes(cyl: CylinderParams, x: Array, stroke: Array) -> tuple[Array, Array]:
    """[m^3] cap- and rod-side volumes at stroke ``x`` (clipped to the stroke for the volume)."""
    xc = jnp.clip(x, 0.0, stroke)
    return cyl.dead_volume_a + cyl.area_a * xc, cyl.dead_volume_b + cyl.area_b * (stroke - xc)


def piston_force(cyl: CylinderParams, fluid: FluidParams, p_a: Array, p_b: Array) -> Array:
    """[N] hydraulic force on the rod, extension positive, from gauge chamber pressures."""
    return (p_a - fluid.p_tank) * cyl.area_a - (p_b - fluid.p_tank) * cyl.area_b


def leakage(
    cyl: CylinderParams, fluid: FluidParams, p_a: Array, p_b: Array
) -> tuple[Array, Array, Array]:
    """Laminar leakage A->B and B->ambient [m^3/s], and their loss power [W] (the oil's
    :func:`fluid.flow_potential` dropped across each gap)."""
    q_ab = cyl.leak_internal * (p_a - p_b)
    q_b_out = cyl.leak_external * (p_b - fluid.p_tank)
    phi_a = flow_potential(fluid, p_a - fluid.p_tank)
    phi_b = flow_potential(fluid, p_b - fluid.p_tank)
    loss = q_ab * (phi_a - phi_b) + q_b_out * phi_b
    return q_ab, q_b_out, loss


def lugre_g(fr: LuGreParams, v: Array) -> Array:
    """[N] Stribeck curve ``g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2)`` (seed 004 eq. 4)."""
    return fr.f_coulomb + (fr.f_static - fr.f_coulomb) * jnp.exp(-((v / fr.v_stribeck) ** 2))


def lugre_rate(fr: LuGreParams, v: Array) -> Array:
    """[1/s] bristle relaxation rate ``sigma0 |v| / g(v)`` of seed 004 eq. 3."""
    return fr.sigma0 * jnp.abs(v) / lugre_g(fr, v)


def lugre_z_update(fr: LuGreParams, z: Array, v: Array, dt: float) -> Array:
    """Exact solution of ``dz/dt = v - k(v) z`` (seed 004 eq. 3) over ``dt`` at constant ``v``.

    Stable for any step: the stiff bristle (time constant ~1 ms) never needs a small ``dt``.
    """
    kdt = lugre_rate(fr, v) * dt
    small = kdt < 1e-4
    safe = jnp.where(small, 1.0, kdt)
    phi = jnp.where(small, 1.0 - 0.5 * kdt, -jnp.expm1(-safe) / safe)  # (1 - e^-kdt) / kdt
    return z * jnp.exp(-kdt) + v * dt * phi


def lugre_force(fr: LuGreParams, z: Array, z_dot: Array, v: Array) -> Array:
    """[N] friction force opposing extension, ``sigma0 z + sigma1 dz/dt + sigma2 v`` (eq. 5)."""
    return fr.sigma0 * z + fr.sigma1 * z_dot + fr.sigma2 * v


def end_stop_force(cyl: CylinderParams, x: Array, v: Array, stroke: Array) -> Array:
    """[N] contact force opposing travel past either end (spring-damper, active in contact),
    plus the end cushions' (:func:`end_stop_damping`)."""
    pen_low = smooth_relu(-x, _END_STOP_WIDTH)
    pen_high = smooth_relu(x - stroke, _END_STOP_WIDTH)
    return cyl.end_stiffness * (pen_high - pen_low) + end_stop_damping(cyl, x, v, stroke) * v


def end_stop_damping(cyl: CylinderParams, x: Array, v: Array, stroke: Array) -> Array:
    """[N s/m] damping active at ``x`` moving at ``v``: the contact's, in contact, and the end
    cushion's while the piston runs into an end (the velocity solve treats both implicitly).

    The cushion (Simscape's "cylinder cushion", lumped as a damper): over the last
    ``cushion_length`` of travel a spear closes the outlet port, so the damping rises smoothly
    from zero to ``cushion_damping``; moving out of the end, a check valve bypasses it.
    """
    pen = smooth_relu(-x, _END_STOP_WIDTH) + smooth_relu(x - stroke, _END_STOP_WIDTH)
    depth_low = jnp.clip(1.0 - x / cyl.cushion_length, 0.0, 1.0)
    depth_high = jnp.clip(1.0 - (stroke - x) / cyl.cushion_length, 0.0, 1.0)
    depth = jnp.where(v < 0.0, depth_low, jnp.where(v > 0.0, depth_high, 0.0))
    cushion = cyl.cushion_damping * depth**2 * (3.0 - 2.0 * depth)  # smoothstep
    return cyl.end_damping * jnp.tanh(pen / _END_STOP_WIDTH) + cushion
