"""Hose friction against Hagen-Poiseuille and Blasius."""

import jax.numpy as jnp
import numpy as np

from excavator_env.params import get_machine
from excavator_env.params.types import HoseParams
from excavator_env.plant.fluid import density, viscosity
from excavator_env.plant.hose import hose_pressure_drop

LAMINAR_RTOL = 1e-3  # Churchill reduces to 64/Re exactly at low Re, up to float32
BLASIUS_RTOL = 0.03  # Churchill vs Blasius at Re 1e5 in a smooth pipe: ~1 % apart (physics 6.1)


def _hose(zeta=0.0, roughness=1e-6):
    return HoseParams(
        diameter=jnp.array([0.01]),
        length=jnp.array([2.0]),
        roughness=jnp.array([roughness]),
        zeta=jnp.array([zeta]),
        wall_modulus=jnp.array([1.0e9]),
    )


def test_laminar_limit_is_hagen_poiseuille():
    fluid = get_machine("jcb_micro").fluid
    q = jnp.array([1e-6])  # Re ~ 4
    dp = hose_pressure_drop(fluid, _hose(), q)
    expected = 128 * viscosity(fluid) * 2.0 * q / (np.pi * 0.01**4)
    np.testing.assert_allclose(dp, expected, rtol=LAMINAR_RTOL)


def test_turbulent_smooth_pipe_matches_blasius():
    fluid = get_machine("jcb_micro").fluid
    nu = viscosity(fluid) / density(fluid)
    v = 1e5 * nu / 0.01
    q = jnp.array([v * np.pi / 4 * 0.01**2])
    dp = hose_pressure_drop(fluid, _hose(), q)
    lam = 0.3164 * 1e5**-0.25
    np.testing.assert_allclose(dp, lam * 2.0 / 0.01 * density(fluid) * v * v / 2, rtol=BLASIUS_RTOL)


def test_odd_finite_and_local_losses_add():
    fluid = get_machine("jcb_micro").fluid
    q = jnp.array([-3e-4, 0.0, 3e-4])
    dp = hose_pressure_drop(fluid, _hose(zeta=2.0), q)
    assert np.all(np.isfinite(dp))
    np.testing.assert_allclose(dp[0], -dp[2], rtol=1e-6)
    assert dp[1] == 0.0
