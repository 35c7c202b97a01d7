"""Random spool (and displacement) inputs over the whole range, 1,000 episodes per machine and
circuit in one batched, compiled run each (experiments/random_episodes.py)."""

import numpy as np
import pytest

from excavator_env.circuits import CIRCUITS
from excavator_env.params import MACHINES
from experiments.random_episodes import random_episodes as run_random_episodes

# Relief override at full pump flow is ~0.5 MPa (conductance 24 l/min per MPa); a spool closing
# faster than the rate-limited PAV can open adds a transient above that.
RELIEF_TOLERANCE = 1.0e6  # [Pa]
LEDGER_CLOSURE = 0.005  # |residual| / input, as on the cycles (DESIGN.md section 4)
# No case is exempt: jcb_micro's EH episode 314, whose batched cavity collapse missed by 5.5 % on
# the three-step port solve, closes on the one-step one; the collapse itself is issue 13's.


CASES = [(m, c) for m in MACHINES for c in sorted(CIRCUITS)]


@pytest.fixture(scope="module", params=CASES, ids=[f"{m}-{c}" for m, c in CASES])
def random_episodes(request):
    return {"case": request.param, **run_random_episodes(*request.param)}


def test_no_nan_or_inf(random_episodes):
    assert np.all(random_episodes["finite"])


def test_no_pressure_below_vapour(random_episodes):
    assert np.min(random_episodes["low"]) >= random_episodes["p_vapour"]


def test_gallery_stays_under_relief_setting(random_episodes):
    assert np.max(random_episodes["high"]) <= random_episodes["relief"] + RELIEF_TOLERANCE


def test_ledger_closes_under_random_inputs(random_episodes):
    ep = random_episodes
    assert np.max(np.abs(ep["residual"]) / ep["energy_in"]) < LEDGER_CLOSURE
