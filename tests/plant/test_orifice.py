"""The orifice law of seed 004 eq. 1 against theory: continuity and the turbulent limit."""

import jax
import jax.numpy as jnp
import numpy as np

from excavator_env.plant.orifice import kv_from_nominal, orifice_flow

RTOL_FLOAT32 = 1e-5  # float32 arithmetic on O(1) values
P_TR = 5.0e4  # [Pa]


def test_value_and_slope_continuous_at_transition():
    kv = 1e-7
    eps = 1e-3 * P_TR
    q_lo, g_lo = orifice_flow(kv, jnp.asarray(P_TR - eps), P_TR)
    q_hi, g_hi = orifice_flow(kv, jnp.asarray(P_TR + eps), P_TR)
    np.testing.assert_allclose(q_lo, q_hi, rtol=2e-3)  # first order in eps: 1e-3 relative
    np.testing.assert_allclose(g_lo, g_hi, rtol=5e-3)


def test_turbulent_branch_is_square_root_law_and_odd():
    kv = 9.33e-8
    dp = jnp.array([-4e6, 1e6, 4e6])
    q, _ = orifice_flow(kv, dp, P_TR)
    np.testing.assert_allclose(q, kv * jnp.sign(dp) * jnp.sqrt(jnp.abs(dp)), rtol=RTOL_FLOAT32)


def test_slope_matches_autodiff():
    dp = jnp.linspace(-2 * P_TR, 2 * P_TR, 41)
    _, g = orifice_flow(1.0, dp, P_TR)
    g_ad = jax.vmap(jax.grad(lambda d: orifice_flow(1.0, d, P_TR)[0]))(dp)
    np.testing.assert_allclose(g, g_ad, rtol=1e-4)


def test_table2_nominal_point():
    """K_v from seed 004 Table 2 gives back 5.6 l/min at 1 MPa (eq. 2)."""
    q_nom = 5.6 / 60000.0
    kv = kv_from_nominal(q_nom, 1e6)
    q, _ = orifice_flow(kv, jnp.asarray(1e6), P_TR)
    np.testing.assert_allclose(q, q_nom, rtol=RTOL_FLOAT32)
