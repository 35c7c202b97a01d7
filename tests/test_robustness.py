"""Random spool (and displacement) inputs over the whole range, 1,000 episodes per machine and
circuit, both machines in one batched, compiled run per circuit (experiments/random_episodes.py)."""

import numpy as np
import pytest

from excavator_env.circuits import CIRCUITS
from excavator_env.params import MACHINES
from experiments.random_episodes import random_episodes as run_random_episodes

# 2,000 episodes of 2 s per circuit: the EH program runs 7.8 s optimised, 26.2 s at the low level
pytestmark = pytest.mark.xla_optimised

# Relief override at full pump flow is ~0.5 MPa (conductance 24 l/min per MPa); a spool closing
# faster than the rate-limited PAV can open adds a transient above that.
RELIEF_TOLERANCE = 1.0e6  # [Pa]
LEDGER_CLOSURE = 0.005  # |residual| / input, as on the cycles (DESIGN.md section 4)
# No case is exempt: jcb_micro's EH episode 314, whose batched cavity collapse missed by 5.5 % on
# the three-step port solve, closes on the one-step one; the collapse itself is issue 13's.


@pytest.fixture(scope="module", params=sorted(CIRCUITS))
def runs(request):
    """machine -> its episodes on the circuit ``request.param``."""
    return run_random_episodes(request.param)


@pytest.mark.parametrize("machine", MACHINES)
def test_no_nan_or_inf(runs, machine):
    assert np.all(runs[machine]["finite"])


@pytest.mark.parametrize("machine", MACHINES)
def test_no_pressure_below_vapour(runs, machine):
    assert np.min(runs[machine]["low"]) >= runs[machine]["p_vapour"]


@pytest.mark.parametrize("machine", MACHINES)
def test_gallery_stays_under_relief_setting(runs, machine):
    assert np.max(runs[machine]["high"]) <= runs[machine]["relief"] + RELIEF_TOLERANCE


@pytest.mark.parametrize("machine", MACHINES)
def test_ledger_closes_under_random_inputs(runs, machine):
    ep = runs[machine]
    assert np.max(np.abs(ep["residual"]) / ep["energy_in"]) < LEDGER_CLOSURE
