"""LuGre friction: the exact bristle update reaches the Stribeck curve (seed 004 eqs. 3-5)."""

import jax.numpy as jnp
import numpy as np

from excavator_env.params import get_machine
from excavator_env.plant.cylinder import lugre_force, lugre_g, lugre_z_update

STEADY_RTOL = 1e-4  # 5 s is >= 70 relaxation times at 2 mm/s: float32 rounding only


def test_steady_state_friction_is_stribeck_curve():
    fr = get_machine("jcb_micro").cylinders.friction
    for v in (0.002, 0.05, -0.1):
        vel = jnp.full(3, v)
        z = jnp.zeros(3)
        for _ in range(500):
            z = lugre_z_update(fr, z, vel, 0.01)  # dt far above the bristle time constant
        force = lugre_force(fr, z, jnp.zeros(3), vel)
        expected = jnp.sign(vel) * lugre_g(fr, vel) + fr.sigma2 * vel
        np.testing.assert_allclose(force, expected, rtol=STEADY_RTOL)


def test_update_is_exact_for_constant_velocity():
    """Two half steps equal one full step: the update is the ODE's exact flow, not a scheme."""
    fr = get_machine("jcb_micro").cylinders.friction
    v, z0 = jnp.full(3, 0.01), jnp.full(3, 1e-5)
    one = lugre_z_update(fr, z0, v, 2e-3)
    two = lugre_z_update(fr, lugre_z_update(fr, z0, v, 1e-3), v, 1e-3)
    np.testing.assert_allclose(one, two, rtol=1e-5)
