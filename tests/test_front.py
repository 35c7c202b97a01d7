"""The front's closed-form 3x3 solve against LAPACK on the machine's own mass matrices."""

import jax.numpy as jnp
import numpy as np

from excavator_env.circuits.front import solve_3x3
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.plant import linkage

SOLVE_RTOL = 1e-5  # float32 rounding of a well-conditioned SPD 3x3 system


def test_adjugate_solve_matches_lapack_on_mass_matrices(machine):
    cycle = get_cycle("jcmas_digging", machine, 0.02)
    rng = np.random.default_rng(0)
    for wp in cycle.waypoints:
        theta = jnp.asarray(inverse_kinematics(machine.linkage, wp))
        mass = np.asarray(linkage.mass_matrix(machine.linkage, theta))
        rhs = rng.normal(size=3)
        expected = np.linalg.solve(mass.astype(np.float64), rhs)
        got = np.asarray(solve_3x3(jnp.asarray(mass), jnp.asarray(rhs, jnp.float32)))
        np.testing.assert_allclose(
            got, expected, rtol=SOLVE_RTOL, atol=SOLVE_RTOL * np.abs(expected).max()
        )
