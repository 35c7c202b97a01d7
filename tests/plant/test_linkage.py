"""Linkage kinematics and dynamics against automatic differentiation of the positions.

The plant writes the chain's Jacobians out (``e_z x (p - pivot)``); here they are checked
against ``jax.jacfwd`` of the positions, and the dynamics against Lagrange's equations formed by
differentiating the kinetic and potential energies.
"""

import equinox as eqx
import jax
import numpy as np
import pytest
from jax import numpy as jnp

from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.params import get_machine
from excavator_env.plant import linkage

# float32 differentiation of the same expressions in another order: rounding only
DERIVATIVE_RTOL = 1e-5
DERIVATIVE_ATOL_SCALE = 1e-5  # [-] of the largest entry, for entries that cancel to ~0


OMEGA = jnp.array([0.4, -0.7, 1.1])  # [rad/s] a fast move on every joint
TIP_FORCE = jnp.array([-3.0e3, 2.0e3])  # [N] a digging reaction on the tip, both components


def _poses(machine_name: str) -> tuple:
    """The linkage and its poses at the JCMAS digging waypoints."""
    machine = get_machine(machine_name)
    cycle = get_cycle("jcmas_digging", machine, 0.02)
    thetas = [jnp.asarray(inverse_kinematics(machine.linkage, wp)) for wp in cycle.waypoints]
    return machine.linkage, thetas


def _close(actual, expected) -> None:
    expected = np.asarray(expected)
    atol = DERIVATIVE_ATOL_SCALE * np.max(np.abs(expected))
    np.testing.assert_allclose(np.asarray(actual), expected, rtol=DERIVATIVE_RTOL, atol=atol)


def _kinetic_energy(lk, theta, omega):
    """[J] sum of 1/2 m |v|^2 and 1/2 I w^2 over the bodies, the velocities by autodiff."""
    v_com = jax.jvp(lambda t: linkage.com_positions(lk, t), (theta,), (omega,))[1]
    masses = lk.mass.at[2].add(lk.payload_mass)
    body_rates = jnp.cumsum(omega)  # absolute angular velocities of boom, arm, bucket
    return 0.5 * jnp.sum(masses * jnp.sum(v_com**2, axis=1)) + 0.5 * jnp.sum(
        lk.inertia * body_rates**2
    )


@pytest.mark.parametrize("machine_name", ["jcb_micro", "casoli_9t"])
def test_dynamics_match_lagrange(machine_name):
    """From an independent kinetic energy T: M = d2T/domega2 and c = dM/dt omega - dT/dtheta;
    Q_g = -dV/dtheta; the stroke Jacobian is the diagonal of jacfwd of the strokes; the tip's
    velocity and generalised force follow from jacfwd of its position."""
    lk, thetas = _poses(machine_name)
    omega = OMEGA
    loaded = eqx.tree_at(lambda p: p.tip_force, lk, TIP_FORCE)

    def mass_of(t):
        return jax.hessian(lambda w: _kinetic_energy(lk, t, w))(omega)

    for theta in thetas:
        _close(linkage.mass_matrix(lk, theta), mass_of(theta))
        m_dot = jax.jvp(mass_of, (theta,), (omega,))[1]
        d_t_d_theta = jax.grad(lambda t: _kinetic_energy(lk, t, omega))(theta)
        _close(linkage.velocity_forces(lk, theta, omega), m_dot @ omega - d_t_d_theta)
        _close(
            linkage.gravity_forces(lk, theta),
            -jax.grad(lambda t: linkage.potential_energy(lk, t))(theta),
        )
        _close(
            linkage.stroke_jacobian(lk, theta),
            jnp.diagonal(jax.jacfwd(lambda t: linkage.strokes(lk, t))(theta)),
        )
        _close(
            linkage.tip_velocity(lk, theta, omega),
            jax.jvp(lambda t: linkage.tip_position(lk, t), (theta,), (omega,))[1],
        )
        tip_jacobian = jax.jacfwd(lambda t: linkage.tip_position(lk, t))(theta)
        _close(linkage.tip_force_generalised(loaded, theta), tip_jacobian.T @ TIP_FORCE)
