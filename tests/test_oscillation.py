"""The front's lightly damped modes against a hand model (experiments/oscillation.py's
linearisation, the evidence for the ~3 Hz swing of casoli_9t on open centre).

Held at rest with the spools centred, each cylinder is a spring on the front's inertia: the oil
column of its loaded chamber, ``A^2 / C``, in parallel with the LuGre bristles' ``sigma_0``
(stuck at rest). The other chamber sits at tank pressure, held there by its make-up check
valve, so its oil adds no stiffness. In joint coordinates ``K = diag(J^2 k)`` on the linkage's
mass matrix ``M``; the modes are the roots of ``det(K - w^2 M) = 0``.
"""

import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.circuits import front, open_centre
from excavator_env.plant import linkage
from experiments.config import RunConfig
from experiments.oscillation import modes
from experiments.simulate import tracking_inputs

# The hand model leaves out leakage, the make-up valve's finite slope and the bristles'
# damping, which shift the modes by about 0.1 %.
MODE_FREQUENCY_RTOL = 0.01
CEILING = 100.0  # [Hz] every front mode (the oil columns' are below 50 Hz on both machines)


def _hand_modes(machine, state) -> np.ndarray:
    """[Hz] the front's three modes from loaded-side oil springs and bristles on ``M``."""
    x, jac = front.geometry(machine, state.theta)
    c_a, c_b = front.chamber_capacitances(machine, x)
    cyl = machine.cylinders
    oil = jnp.where(state.p_a > state.p_b, cyl.area_a**2 / c_a, cyl.area_b**2 / c_b)
    k = np.diag(np.asarray(jac**2 * (oil + cyl.friction.sigma0), np.float64))
    m = np.asarray(linkage.mass_matrix(machine.linkage, state.theta), np.float64)
    return np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real)) / (2 * np.pi)


@pytest.mark.parametrize("machine_name", ["jcb_micro", "casoli_9t"])
def test_the_front_rings_on_its_oil_columns_and_bristles(machine_name):
    inp = tracking_inputs(RunConfig.model_validate({"machine": {"name": machine_name}}))
    state = open_centre.initial_state(inp.machine, inp.theta0)
    command = open_centre.Command(spool=jnp.zeros(3), speed=inp.speed)
    found = [m["frequency_hz"] for m in modes(inp.machine, state, command, CEILING)]
    expected = _hand_modes(inp.machine, state)
    # the bucket's stiff column can be overdamped by its bristles: match what rings
    assert len(found) >= 2
    for f in found:
        nearest = expected[np.argmin(np.abs(expected - f))]
        assert abs(f - nearest) < MODE_FREQUENCY_RTOL * nearest, (f, expected)
    boom = modes(inp.machine, state, command, CEILING)[0]
    assert max(boom["participation"], key=boom["participation"].get) in ("omega_boom", "p_a_boom")
