"""The fixed-step plant against an adaptive stiff solve of the same right-hand side (DESIGN.md 3).

The reference integrates ``open_centre.rhs`` with Kvaerno5 under error control in float64, the
operator sampled at the same instants and its command held over each control interval. It runs
the cycle's first :data:`REFERENCE_INTERVALS`; the closed loop is causal, so the fixed step's
ledger over the same intervals is the sum of its full run's first interval ledgers. The whole
cycle is ``python experiments/reference_solve.py`` (docs/model.md gives its figures).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from controllers import operator
from excavator_env.circuits import open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.rollout import as_float64, reference_cycle
from tests.conftest import CONTROL_DT, DEFAULT_SUBSTEPS, assert_ledgers_agree

# the adaptive float64 solve runs long: the module took 245 s optimised, 262 s at the low level
pytestmark = pytest.mark.xla_optimised

# digging only, the cycle issue 13 names for every circuit's reference (levelling is held by
# convergence)
CYCLES = ("jcmas_digging",)
# [control intervals] 6 s of digging's 15.8: the penetration, the drag, the curl and the loaded
# lift, the highest pressures of the cycle; the whole cycle took 523-880 s of one test worker
REFERENCE_INTERVALS = 300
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
            refs = (cycle.x_ref[:REFERENCE_INTERVALS], cycle.v_ref[:REFERENCE_INTERVALS])
            args = as_float64((*map(jnp.asarray, refs), theta0))
            _, ledger, _ = reference_cycle(
                open_centre, params, gains, *args, params.drive.speed_nominal, CONTROL_DT
            )
            runs[name] = {k: float(v) for k, v in ledger.items()}
    return runs


@pytest.mark.parametrize("name", CYCLES)
def test_fixed_step_agrees_with_the_adaptive_reference(cycle_runs, reference_runs, name):
    _, _, series = cycle_runs[(name, DEFAULT_SUBSTEPS)]
    fixed = {k: float(np.sum(v[:REFERENCE_INTERVALS], dtype=np.float64))
             for k, v in series["ledger_step"].items()}  # fmt: skip
    reference = reference_runs[name]
    assert abs(reference["residual"]) < REFERENCE_CLOSURE * reference["input"]
    assert_ledgers_agree(fixed, reference)
