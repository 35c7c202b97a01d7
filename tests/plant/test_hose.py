"""Hose friction against Hagen-Poiseuille and Blasius."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np

from excavator_env.params import get_machine
from excavator_env.params.types import HoseParams
from excavator_env.plant.fluid import density, viscosity
from excavator_env.plant.hose import PORT_ITERATIONS, hose_pressure_drop, port_pressure
from excavator_env.plant.orifice import orifice_flow

LAMINAR_RTOL = 1e-3  # Churchill reduces to 64/Re exactly at low Re, up to float32
PORT_RTOL = 1e-5  # [-] of the hose drop: the Newton solve converged ...
PORT_ATOL = 1.0  # [Pa] ... to float32's resolution of a 2 MPa port pressure (0.25 Pa)
CONVERGED_ITERATIONS = 4  # Newton steps from the chamber pressure to float32 resolution
# [-] of the hose drop: one Newton step from a guess whose flow is 40 % off the valve's leaves
# 5e-6 (float64); 1e-4 keeps the claim "second order in the flow's error" with room
ONE_STEP_RTOL = 1e-4
NEWTON_ORDER_RATIO = 3.0  # [-] halving a guess's flow error cuts one step's error ~4 x (quadratic)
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


_P_SUPPLY, _P_CHAMBER = 10.0e6, jnp.full(4, 2.0e6)  # [Pa]
_KV = jnp.array([1e-10, 1e-9, 1e-8, 5e-8])  # [m^3/(s sqrt(Pa))] 0.02 to 9 l/min


def _valve(port):
    """A valve edge from a 10 MPa supply into the port: flow and its slope on the port."""
    q, slope = orifice_flow(_KV, _P_SUPPLY - port, 0.2e6)
    return q, -slope


def _four_hoses():
    return jax.tree.map(lambda leaf: jnp.repeat(leaf, 4), _hose(zeta=2.0))


def test_port_pressure_balances_the_hose_against_its_valve():
    """A valve edge from a 10 MPa supply into a hose towards a chamber at 2 MPa: the solved port
    sits the hose drop at the valve's flow above the chamber, over laminar to turbulent flows."""
    fluid, hose = get_machine("jcb_micro").fluid, _four_hoses()
    port, _ = port_pressure(fluid, hose, _P_CHAMBER, _valve, _P_CHAMBER, CONVERGED_ITERATIONS)
    drop = hose_pressure_drop(fluid, hose, _valve(port)[0])
    np.testing.assert_allclose(port - _P_CHAMBER, drop, rtol=PORT_RTOL, atol=PORT_ATOL)
    assert np.all(np.asarray(drop) > 0.0)


def test_one_newton_step_from_the_piston_flow_guess_balances_to_second_order():
    """The circuits take :data:`PORT_ITERATIONS` steps from the hose drop at the piston's flow;
    with that flow off the valve's by 10 to 40 %, as in a transient, the balance error stays a
    fraction of the drop and shrinks quadratically with the guess's error (float64)."""
    with jax.enable_x64(True):
        fluid, hose = get_machine("jcb_micro").fluid, _four_hoses()
        p_chamber = _P_CHAMBER.astype(jnp.float64)
        exact, _ = port_pressure(fluid, hose, p_chamber, _valve, p_chamber, CONVERGED_ITERATIONS)
        q, drop = _valve(exact)[0], exact - p_chamber
        errors = []
        for flow_error in (0.4, 0.2, 0.1):
            guess = p_chamber + hose_pressure_drop(fluid, hose, (1.0 - flow_error) * q)
            port, _ = port_pressure(fluid, hose, p_chamber, _valve, guess)
            residual = port - p_chamber - hose_pressure_drop(fluid, hose, _valve(port)[0])
            errors.append(np.abs(np.asarray(residual / drop)))
    assert PORT_ITERATIONS == 1
    assert np.all(errors[0] <= ONE_STEP_RTOL), errors[0]
    # the laminar hose (first) is linear: its one step is exact to float64's rounding of the port
    for coarse, fine in itertools.pairwise(errors):
        assert np.all(coarse[1:] >= NEWTON_ORDER_RATIO * fine[1:]), (coarse, fine)
