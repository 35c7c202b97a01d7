"""Planar boom-arm-bucket linkage on a fixed kingpost: kinematics, cylinder geometry, dynamics.

Generalised coordinates are the relative joint angles ``theta`` (3,). Each cylinder spans two
adjacent bodies, so its length depends on one joint only and the cylinder Jacobian is diagonal.
The bucket cylinder acts through the four-bar J-H-K (upper branch). Equations of motion are
Lagrange's for rigid bodies: ``M(theta) theta'' + c(theta, omega) = Q_g + J_c^T F + J_tip^T F_tip``
with the mass matrix and velocity terms from the centre-of-mass Jacobians (``jax.jacfwd``).
"""

import jax
from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import LinkageParams


def _rot(angle: Array) -> Array:
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.array([[c, -s], [s, c]])


def _frames(lk: LinkageParams, theta: Array) -> tuple[Array, Array, Array, Array, Array]:
    """Absolute rotations of boom, arm, bucket and origins of arm (A) and bucket (L) frames."""
    r1 = _rot(theta[0])
    r2 = _rot(theta[0] + theta[1])
    r3 = _rot(theta[0] + theta[1] + theta[2])
    a = r1 @ jnp.array([lk.boom_length, 0.0])
    pin_l = a + r2 @ jnp.array([lk.arm_length, 0.0])
    return r1, r2, r3, a, pin_l


def tip_position(lk: LinkageParams, theta: Array) -> Array:
    """[m] bucket tip M in the base frame, shape (2,)."""
    _, _, r3, _, pin_l = _frames(lk, theta)
    return pin_l + r3 @ lk.bucket_tip


def joint_positions(lk: LinkageParams, theta: Array) -> Array:
    """[m] boom foot B, arm pin A, bucket pin L and tip M in the base frame, shape (4, 2)."""
    _, _, r3, a, pin_l = _frames(lk, theta)
    return jnp.stack([jnp.zeros(2), a, pin_l, pin_l + r3 @ lk.bucket_tip])


def tip_velocity(lk: LinkageParams, theta: Array, omega: Array) -> Array:
    """[m/s] bucket tip velocity in the base frame, shape (2,)."""
    return jax.jvp(lambda t: tip_position(lk, t), (theta,), (omega,))[1]


def com_positions(lk: LinkageParams, theta: Array) -> Array:
    """[m] centres of mass of boom, arm and bucket in the base frame, shape (3, 2)."""
    r1, r2, r3, a, pin_l = _frames(lk, theta)
    return jnp.stack([r1 @ lk.com[0], a + r2 @ lk.com[1], pin_l + r3 @ lk.com[2]])


def _four_bar_h(lk: LinkageParams, theta3: Array) -> Array:
    """Link pin H (arm frame): intersection of circles about J and K, upper branch."""
    k = jnp.array([lk.arm_length, 0.0]) + _rot(theta3) @ lk.bucket_link_pin
    d_vec = k - lk.link_pivot
    d = jnp.linalg.norm(d_vec)
    a = (lk.link_arm_length**2 - lk.link_bucket_length**2 + d * d) / (2.0 * d)
    h = jnp.sqrt(jnp.maximum(lk.link_arm_length**2 - a * a, 0.0))
    unit = d_vec / d
    normal = jnp.array([-unit[1], unit[0]])
    return lk.link_pivot + a * unit + h * normal


def cylinder_lengths(lk: LinkageParams, theta: Array) -> Array:
    """[m] pin-to-pin lengths of the boom, arm and bucket cylinders, shape (3,)."""
    boom = jnp.linalg.norm(_rot(theta[0]) @ lk.boom_cyl_rod - lk.boom_cyl_base)
    arm_rod = jnp.array([lk.boom_length, 0.0]) + _rot(theta[1]) @ lk.arm_cyl_rod
    arm = jnp.linalg.norm(arm_rod - lk.arm_cyl_base)
    bucket = jnp.linalg.norm(_four_bar_h(lk, theta[2]) - lk.bucket_cyl_base)
    return jnp.stack([boom, arm, bucket])


def strokes(lk: LinkageParams, theta: Array) -> Array:
    """[m] cylinder strokes from fully retracted, shape (3,)."""
    return cylinder_lengths(lk, theta) - lk.cylinder_min_length


def stroke_jacobian(lk: LinkageParams, theta: Array) -> Array:
    """[m/rad] ``dx_i / dtheta_i`` (the Jacobian is diagonal), shape (3,): the moment arms."""
    return jnp.diagonal(jax.jacfwd(lambda t: cylinder_lengths(lk, t))(theta))


def angles_from_strokes(
    lk: LinkageParams, stroke: Array, theta_guess: Array, iterations: int = 12
) -> Array:
    """[rad] joint angles at which the cylinders have strokes ``stroke`` [m], shape (3,).

    Each cylinder spans one joint, so Newton's method runs per joint on the diagonal Jacobian,
    from ``theta_guess`` (which picks the branch); it converges quadratically in a few steps.
    """

    def newton(theta, _):
        return theta - (strokes(lk, theta) - stroke) / stroke_jacobian(lk, theta), None

    theta, _ = jax.lax.scan(newton, theta_guess, None, length=iterations)
    return theta


def _body_masses(lk: LinkageParams) -> Array:
    return lk.mass.at[2].add(lk.payload_mass)


def mass_matrix(lk: LinkageParams, theta: Array) -> Array:
    """[kg m^2] generalised mass matrix, shape (3, 3)."""
    jac = jax.jacfwd(lambda t: com_positions(lk, t))(theta)  # (3 bodies, 2, 3 joints)
    masses = _body_masses(lk)
    rot_jac = jnp.tril(
        jnp.ones((3, 3))
    )  # absolute angular velocity of body k = sum theta_dot[:k+1]
    translational = jnp.einsum("k,kdi,kdj->ij", masses, jac, jac)
    # the payload is a point mass at the bucket's centre of mass: no rotational inertia of its own
    rotational = jnp.einsum("k,ki,kj->ij", lk.inertia, rot_jac, rot_jac)
    return translational + rotational


def velocity_forces(lk: LinkageParams, theta: Array, omega: Array) -> Array:
    """[N m] Coriolis and centripetal terms ``sum_k m_k J_k^T (dJ_k/dt omega)``, shape (3,)."""

    def com_velocity(t: Array) -> Array:
        return jax.jvp(lambda s: com_positions(lk, s), (t,), (omega,))[1]

    jac = jax.jacfwd(lambda t: com_positions(lk, t))(theta)
    convective = jax.jvp(com_velocity, (theta,), (omega,))[1]  # (3, 2) = J_dot omega
    return jnp.einsum("k,kdi,kd->i", _body_masses(lk), jac, convective)


def potential_energy(lk: LinkageParams, theta: Array) -> Array:
    """[J] gravitational potential energy of the front (zero at the boom-foot height)."""
    return lk.gravity * jnp.sum(_body_masses(lk) * com_positions(lk, theta)[:, 1])


def gravity_forces(lk: LinkageParams, theta: Array) -> Array:
    """[N m] generalised gravity forces ``-dV/dtheta``, shape (3,)."""
    return -jax.grad(lambda t: potential_energy(lk, t))(theta)


def kinetic_energy(lk: LinkageParams, theta: Array, omega: Array) -> Array:
    """[J] kinetic energy ``omega^T M omega / 2``."""
    return 0.5 * omega @ mass_matrix(lk, theta) @ omega


def tip_force_generalised(lk: LinkageParams, theta: Array) -> Array:
    """[N m] generalised force of the external tip force, ``J_tip^T F_tip``, shape (3,)."""
    jac_tip = jax.jacfwd(lambda t: tip_position(lk, t))(theta)
    return jac_tip.T @ lk.tip_force
