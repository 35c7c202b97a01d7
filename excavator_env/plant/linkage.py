"""Planar boom-arm-bucket linkage on a fixed kingpost: kinematics, cylinder geometry, dynamics.

Generalised coordinates are the relative joint angles ``theta`` (3,). Each cylinder spans two
adjacent bodies, so its length depends on one joint only and the cylinder Jacobian is diagonal.
The bucket cylinder acts through the four-bar J-H-K (upper branch). Equations of motion are
Lagrange's for rigid bodies: ``M(theta) theta'' + c(theta, omega) = Q_g + J_c^T F + J_tip^T F_tip``
with the mass matrix and velocity terms from the point Jacobians of the serial chain: joint ``i``
moves a point ``p`` of body ``k >= i`` at ``e_z x (p - pivot_i)`` per unit rate. They are written
out as sums of 2-vector products, not differentiated (``jax.jacfwd``) or contracted (einsum): on
XLA's CPU backend that form fuses into a few kernels, and it made the plant step 1.7 times as
fast at 1,024 envs (benchmarks/plant_speed.py). tests/plant/test_linkage.py checks each term
against automatic differentiation.
"""

import jax
from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import LinkageParams


def _rotate(angle: Array, vector: Array) -> Array:
    """``vector`` (2,) turned by ``angle`` [rad]. Written out rather than as a matrix product:
    XLA fuses the elementwise form, where each 2x2 ``dot`` is a kernel call of its own."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


def _frames(lk: LinkageParams, theta: Array) -> tuple[Array, Array, Array, Array, Array]:
    """Absolute angles of boom, arm, bucket [rad] and origins of arm (A) and bucket (L) frames."""
    phi1 = theta[0]
    phi2 = phi1 + theta[1]
    phi3 = phi2 + theta[2]
    a = lk.boom_length * jnp.stack([jnp.cos(phi1), jnp.sin(phi1)])
    pin_l = a + lk.arm_length * jnp.stack([jnp.cos(phi2), jnp.sin(phi2)])
    return phi1, phi2, phi3, a, pin_l


def tip_position(lk: LinkageParams, theta: Array) -> Array:
    """[m] bucket tip M in the base frame, shape (2,)."""
    _, _, phi3, _, pin_l = _frames(lk, theta)
    return pin_l + _rotate(phi3, lk.bucket_tip)


def joint_positions(lk: LinkageParams, theta: Array) -> Array:
    """[m] boom foot B, arm pin A, bucket pin L and tip M in the base frame, shape (4, 2)."""
    _, _, phi3, a, pin_l = _frames(lk, theta)
    return jnp.stack([jnp.zeros(2), a, pin_l, pin_l + _rotate(phi3, lk.bucket_tip)])


def tip_velocity(lk: LinkageParams, theta: Array, omega: Array) -> Array:
    """[m/s] bucket tip velocity in the base frame, shape (2,)."""
    arms = _tip_lever_arms(lk, theta)
    return sum(omega[i] * _perp(arms[i]) for i in range(3))


def com_positions(lk: LinkageParams, theta: Array) -> Array:
    """[m] centres of mass of boom, arm and bucket in the base frame, shape (3, 2)."""
    phi1, phi2, phi3, a, pin_l = _frames(lk, theta)
    return jnp.stack(
        [_rotate(phi1, lk.com[0]), a + _rotate(phi2, lk.com[1]), pin_l + _rotate(phi3, lk.com[2])]
    )


def _four_bar_h(lk: LinkageParams, theta3: Array) -> Array:
    """Link pin H (arm frame): intersection of circles about J and K, upper branch."""
    k = jnp.array([lk.arm_length, 0.0]) + _rotate(theta3, lk.bucket_link_pin)
    d_vec = k - lk.link_pivot
    d = jnp.linalg.norm(d_vec)
    a = (lk.link_arm_length**2 - lk.link_bucket_length**2 + d * d) / (2.0 * d)
    h = jnp.sqrt(jnp.maximum(lk.link_arm_length**2 - a * a, 0.0))
    unit = d_vec / d
    normal = jnp.array([-unit[1], unit[0]])
    return lk.link_pivot + a * unit + h * normal


def cylinder_lengths(lk: LinkageParams, theta: Array) -> Array:
    """[m] pin-to-pin lengths of the boom, arm and bucket cylinders, shape (3,)."""
    boom = jnp.linalg.norm(_rotate(theta[0], lk.boom_cyl_rod) - lk.boom_cyl_base)
    arm_rod = jnp.array([lk.boom_length, 0.0]) + _rotate(theta[1], lk.arm_cyl_rod)
    arm = jnp.linalg.norm(arm_rod - lk.arm_cyl_base)
    bucket = jnp.linalg.norm(_four_bar_h(lk, theta[2]) - lk.bucket_cyl_base)
    return jnp.stack([boom, arm, bucket])


def strokes(lk: LinkageParams, theta: Array) -> Array:
    """[m] cylinder strokes from fully retracted, shape (3,)."""
    return cylinder_lengths(lk, theta) - lk.cylinder_min_length


def strokes_and_jacobian(lk: LinkageParams, theta: Array) -> tuple[Array, Array]:
    """[m] strokes and [m/rad] ``dx_i / dtheta_i``, shape (3,) each: the moment arms.

    The Jacobian is diagonal, so one forward derivative along ``(1, 1, 1)`` is its diagonal.
    """
    lengths, rates = jax.jvp(lambda t: cylinder_lengths(lk, t), (theta,), (jnp.ones_like(theta),))
    return lengths - lk.cylinder_min_length, rates


def stroke_jacobian(lk: LinkageParams, theta: Array) -> Array:
    """[m/rad] ``dx_i / dtheta_i`` (the Jacobian is diagonal), shape (3,): the moment arms."""
    return strokes_and_jacobian(lk, theta)[1]


def angles_from_strokes(
    lk: LinkageParams, stroke: Array, theta_guess: Array, iterations: int = 12
) -> Array:
    """[rad] joint angles at which the cylinders have strokes ``stroke`` [m], shape (3,).

    Each cylinder spans one joint, so Newton's method runs per joint on the diagonal Jacobian,
    from ``theta_guess`` (which picks the branch); it converges quadratically in a few steps.
    """

    def newton(theta, _):
        current, rates = strokes_and_jacobian(lk, theta)
        return theta - (current - stroke) / rates, None

    theta, _ = jax.lax.scan(newton, theta_guess, None, length=iterations)
    return theta


def _perp(v: Array) -> Array:
    """Vectors (..., 2) turned by +90 degrees: ``e_z x v``."""
    return jnp.stack([-v[..., 1], v[..., 0]], axis=-1)


def _dot(a: Array, b: Array) -> Array:
    """Dot products of 2-vectors over the last axis, written out so that XLA fuses them."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _pivots(lk: LinkageParams, theta: Array) -> Array:
    """[m] joints B (boom foot, the origin), A and L in the base frame, shape (3, 2)."""
    _, _, _, a, pin_l = _frames(lk, theta)
    return jnp.stack([jnp.zeros(2), a, pin_l])


def _lever_arms(lk: LinkageParams, theta: Array) -> tuple[Array, Array]:
    """[m] ``r[k, i] = com_k - pivot_i``, shape (3, 3, 2), and the pivots (3, 2).

    Joint ``i`` moves body ``k >= i``; its centre of mass at ``e_z x r[k, i]`` per unit rate.
    """
    pivots = _pivots(lk, theta)
    return com_positions(lk, theta)[:, None, :] - pivots[None, :, :], pivots


def _tip_lever_arms(lk: LinkageParams, theta: Array) -> Array:
    """[m] tip minus each pivot, shape (3, 2): every joint moves the tip (on the bucket)."""
    return tip_position(lk, theta) - _pivots(lk, theta)


def _body_masses(lk: LinkageParams) -> Array:
    return lk.mass.at[2].add(lk.payload_mass)


def mass_matrix(lk: LinkageParams, theta: Array) -> Array:
    """[kg m^2] generalised mass matrix, shape (3, 3):
    ``M_ij = sum_{k >= max(i, j)} m_k r_ki . r_kj + I_k``. The payload is a point mass at the
    bucket's centre of mass, with no rotational inertia of its own."""
    r, _ = _lever_arms(lk, theta)
    masses = _body_masses(lk)
    rows = [
        [
            sum(masses[k] * _dot(r[k, i], r[k, j]) + lk.inertia[k] for k in range(max(i, j), 3))
            for j in range(3)
        ]
        for i in range(3)
    ]
    return jnp.stack([jnp.stack(row) for row in rows])


def velocity_forces(lk: LinkageParams, theta: Array, omega: Array) -> Array:
    """[N m] Coriolis and centripetal terms ``sum_k m_k J_k^T (dJ_k/dt omega)``, shape (3,).

    Column ``i`` of ``dJ_k/dt`` is ``e_z x (v_k - v_pivot_i)``; the rotational part of the mass
    matrix is constant and adds none.
    """
    r, pivots = _lever_arms(lk, theta)
    masses = _body_masses(lk)
    v_pivot = [
        sum((omega[j] * _perp(pivots[i] - pivots[j]) for j in range(i)), jnp.zeros(2))
        for i in range(3)
    ]
    forces = [jnp.zeros(()) for _ in range(3)]
    for k in range(3):
        v_com = sum(omega[j] * _perp(r[k, j]) for j in range(k + 1))
        convective = sum(omega[j] * _perp(v_com - v_pivot[j]) for j in range(k + 1))
        for i in range(k + 1):
            forces[i] = forces[i] + masses[k] * _dot(_perp(r[k, i]), convective)
    return jnp.stack(forces)


def potential_energy(lk: LinkageParams, theta: Array) -> Array:
    """[J] gravitational potential energy of the front (zero at the boom-foot height)."""
    return lk.gravity * jnp.sum(_body_masses(lk) * com_positions(lk, theta)[:, 1])


def gravity_forces(lk: LinkageParams, theta: Array) -> Array:
    """[N m] generalised gravity forces ``-dV/dtheta``, shape (3,): the weight's moment about
    each joint, ``-g sum_{k >= i} m_k (x_k - x_pivot_i)``."""
    r, _ = _lever_arms(lk, theta)
    masses = _body_masses(lk)
    return -lk.gravity * jnp.stack(
        [sum(masses[k] * r[k, i, 0] for k in range(i, 3)) for i in range(3)]
    )


def kinetic_energy(lk: LinkageParams, theta: Array, omega: Array) -> Array:
    """[J] kinetic energy ``omega^T M omega / 2``."""
    return 0.5 * jnp.sum(omega[:, None] * mass_matrix(lk, theta) * omega[None, :])


def tip_force_generalised(lk: LinkageParams, theta: Array) -> Array:
    """[N m] generalised force of the external tip force, ``J_tip^T F_tip``, shape (3,)."""
    return _dot(_perp(_tip_lever_arms(lk, theta)), lk.tip_force)
