"""Random spool (and displacement) inputs over the whole range, 1,000 episodes per machine and
circuit, both machines in one batched, compiled run per circuit (experiments/random_episodes.py)."""

import numpy as np
import pytest
from jax import numpy as jnp

from excavator_env.circuits import CIRCUITS, electro_hydraulic
from excavator_env.circuits.load_sensing import ExcavatorState
from excavator_env.energy import LOSS_KEYS
from excavator_env.integrate import hold_substeps, n_substeps
from excavator_env.params import MACHINES, get_machine
from experiments.random_episodes import CONTROL_DT, SIM_DT
from experiments.random_episodes import random_episodes as run_random_episodes

# 2,000 episodes of 2 s per circuit: the EH program runs 7.8 s optimised, 26.2 s at the low level
pytestmark = pytest.mark.xla_optimised

# Relief override at full pump flow is ~0.5 MPa (conductance 24 l/min per MPa); a spool closing
# faster than the rate-limited PAV can open adds a transient above that.
RELIEF_TOLERANCE = 1.0e6  # [Pa]
LEDGER_CLOSURE = 0.005  # |residual| / input, as on the cycles (DESIGN.md section 4)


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


# The state jcb_micro's EH random episode 149 reaches on some CPUs (interval 36, after its first
# substep; session 38): the arm's retract path meters into an intermediate chamber a few kPa
# below the gallery with p_LS above the gallery. There the flow-sharing compensator's short fixed
# point does not converge, and its flow differentiated through it rose with the port pressure:
# without flow_sharing.passive_slopes the step's chamber row turned indefinite and the gallery
# fell 6.8 MPa in 2 ms (to -5.0 MPa absolute, compensators -5.1 kJ), and the episode missed the
# ledger bound by 0.76 % of input.
TURNOVER_STATE = dict(
    theta=[0.34658730030059814, -1.6754802465438843, -0.015130961313843727],
    omega=[-0.3465902507305145, 0.019488124176859856, -0.0553269200026989],
    p_a=[4119416.5, 498767.03125, 108800.375],
    p_b=[100479.203125, 1770420.0, 279321.03125],
    p_sys=1788304.875,
    spool=[-0.9844710826873779, -0.27646881341934204, 0.9567083716392517],
    alpha=0.016836052760481834,
    rate=-0.025948725640773773,
    alpha_set=0.01544355321675539,
    z=[-0.0001250000059371814, -0.00012685684487223625, 0.00012502782919909805],
    speed=111.85099792480469,
    cavity_a=[0.0, 0.0, 0.0],
    cavity_b=[0.0, 0.0, 0.0],
)
TURNOVER_COMMAND = dict(
    spool=[-0.9883632659912109, -0.27016139030456543, 0.9634881019592285],
    displacement=0.04647088050842285,
)


def test_a_step_through_a_compensator_turnover_stays_physical():
    """One control interval from the turnover state: the gallery stays above vapour pressure
    and no loss category turns negative (a throttling edge cannot deliver energy)."""
    machine = get_machine("jcb_micro")
    state = ExcavatorState(**{k: jnp.asarray(v, jnp.float32) for k, v in TURNOVER_STATE.items()})
    command = electro_hydraulic.Command(
        spool=jnp.asarray(TURNOVER_COMMAND["spool"]),
        speed=machine.drive.speed_nominal,
        displacement=jnp.asarray(TURNOVER_COMMAND["displacement"]),
    )
    n_sub = n_substeps(CONTROL_DT, SIM_DT)
    end, energies = hold_substeps(electro_hydraulic, machine, state, command, SIM_DT, n_sub)
    assert float(end.p_sys) >= machine.fluid.p_vapour
    assert min(float(energies[key]) for key in LOSS_KEYS) >= 0.0
