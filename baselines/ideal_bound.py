"""The ``ideal_bound`` reference: the least input any circuit could need on a cycle.

A lossless supply that delivers to each actuator, at that actuator's own pressure, exactly the
power it draws, and takes nothing back (none of the circuits here recovers energy):
``E = sum_i integral max(F_i v_i, 0) dt``. The rod forces follow from inverse dynamics of the
reference motion, ``J F = M(theta) theta_dd + c(theta, omega) - g(theta) - J_tip^T F_tip``
(the front's equation of motion in :mod:`excavator_env.circuits.front`), with the joint path
from the reference strokes; no friction, no throttling, no compression. Every simulated strategy
pays at least this on the same cycle.
"""

import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.cycles.jcmas import Cycle, inverse_kinematics
from excavator_env.params.types import MachineParams
from excavator_env.plant import linkage


@jax.jit
def _actuator_power(lk, x_ref, v_ref, theta0, control_dt):
    """[W] ``F_i v_i`` per actuator at each reference sample, shape (n_steps, 3)."""

    def angles(guess, stroke):
        theta = linkage.angles_from_strokes(lk, stroke, guess)
        return theta, theta

    _, theta = jax.lax.scan(angles, theta0, x_ref)
    jac = jax.vmap(lambda t: linkage.stroke_jacobian(lk, t))(theta)
    omega = v_ref / jac
    # central differences inside, one-sided at the ends (the cycle starts and ends at rest)
    omega_dot = jnp.gradient(omega, control_dt, axis=0)

    def joint_torque(t, w, w_dot):
        return (
            linkage.mass_matrix(lk, t) @ w_dot
            + linkage.velocity_forces(lk, t, w)
            - linkage.gravity_forces(lk, t)
            - linkage.tip_force_generalised(lk, t)
        )

    torque = jax.vmap(joint_torque)(theta, omega, omega_dot)  # J F, per joint [N m]
    return torque * omega


def ideal_bound(machine: MachineParams, cycle: Cycle) -> dict[str, float]:
    """[J] the bound's input (``input``) and each actuator's gross positive work
    (``boom``, ``arm``, ``bucket``) on a tracking cycle."""
    lk = machine.linkage
    theta0 = jnp.asarray(inverse_kinematics(lk, cycle.waypoints[0]))
    power = np.asarray(
        _actuator_power(
            lk, jnp.asarray(cycle.x_ref), jnp.asarray(cycle.v_ref), theta0, cycle.control_dt
        )
    )
    work = np.maximum(power, 0.0).sum(axis=0) * cycle.control_dt
    return {
        "input": float(work.sum()),
        **dict(zip(("boom", "arm", "bucket"), map(float, work), strict=True)),
    }
