"""The fixed-step plant against an adaptive stiff solve of the same right-hand side (DESIGN.md 3).

The reference integrates ``open_centre.rhs`` with Kvaerno5 under error control in float64, the
operator sampled at the same instants and its command held over each control interval.
"""

import jax
import jax.numpy as jnp
import pytest

from controllers import operator
from excavator_env.circuits import open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.rollout import as_float64, reference_cycle
from tests.conftest import CONTROL_DT, DEFAULT_SUBSTEPS, assert_ledgers_agree

# digging only, the cycle issue 13 names for every circuit's reference: an adaptive float64 run
# of one cycle took 689 s at rtol 1e-7 on 2 cores beside a second test worker, 523 s at the
# default 1e-5 with the fixed-step runs (levelling is held by convergence)
CYCLES = ("jcmas_digging",)
REFERENCE_CLOSURE = 0.005  # |residual| / input, as for the fixed-step ledger


@pytest.fixture(scope="module")
def reference_runs(machine):
    runs = {}
    with jax.enable_x64(True):
        params = as_float64(machine)
        gains = as_float64(operator.default_params(machine))
        for name in CYCLES:
            cycle = get_cycle(name, machine, CONTROL_DT)
            theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
            args = as_float64((jnp.asarray(cycle.x_ref), jnp.asarray(cycle.v_ref), theta0))
            _, ledger, _ = reference_cycle(
                open_centre, params, gains, *args, params.drive.speed_nominal, CONTROL_DT
            )
            runs[name] = {k: float(v) for k, v in ledger.items()}
    return runs


@pytest.mark.parametrize("name", CYCLES)
def test_fixed_step_agrees_with_the_adaptive_reference(cycle_runs, reference_runs, name):
    _, fixed, _ = cycle_runs[(name, DEFAULT_SUBSTEPS)]
    reference = reference_runs[name]
    assert abs(reference["residual"]) < REFERENCE_CLOSURE * reference["input"]
    assert_ledgers_agree(fixed, reference)
