"""Random spool (and displacement) inputs over the whole range, 1,000 episodes per circuit in one
batched, compiled run each."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.circuits import CIRCUITS
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.integrate import hold_substeps

N_EPISODES = 1000
N_INTERVALS = 100  # 2 s at control_dt = 0.02 s
HOLD = 10  # control intervals a random command is held (0.2 s)
SIM_DT = 0.002  # [s] the default
# Relief override at full pump flow is ~0.5 MPa (conductance 24 l/min per MPa); a spool closing
# faster than the rate-limited PAV can open adds a transient above that.
RELIEF_TOLERANCE = 1.0e6  # [Pa]
LEDGER_CLOSURE = 0.005  # |residual| / input, as on the cycles


@pytest.fixture(scope="module", params=sorted(CIRCUITS))
def random_episodes(machine, request):
    circuit = CIRCUITS[request.param]
    cycle = get_cycle("jcmas_digging", machine, 0.02)
    theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    state0 = circuit.initial_state(machine, theta0)
    speed = jnp.asarray(machine.drive.speed_nominal)

    def episode(key):
        # spools in [-1, 1] and, as a fourth entry, a displacement command in [0, 1]
        commands = jax.random.uniform(key, (N_INTERVALS // HOLD, 4), minval=-1.0, maxval=1.0)
        commands = jnp.repeat(commands, HOLD, axis=0)

        def interval(carry, command_row):
            state, totals = carry
            command = circuit.Command(spool=command_row[:3], speed=speed)
            if request.param == "electro_hydraulic":
                command = command._replace(displacement=0.5 * (command_row[3] + 1.0))
            state, energies, _ = hold_substeps(circuit.step, machine, state, command, SIM_DT, 10)
            totals = {k: totals[k] + energies[k] for k in totals}
            low = jnp.minimum(jnp.min(state.p_a), jnp.min(state.p_b))
            return (state, totals), (low, state.p_sys)

        totals0 = {"input": 0.0, "residual": 0.0}
        (state, totals), (low, p_sys) = jax.lax.scan(interval, (state0, totals0), commands)
        finite = jnp.all(
            jnp.array([jnp.all(jnp.isfinite(leaf)) for leaf in jax.tree.leaves(state)])
        )
        return finite, jnp.min(low), jnp.max(p_sys), totals["input"], totals["residual"]

    keys = jax.random.split(jax.random.key(0), N_EPISODES)
    relief = machine.relief if request.param == "open_centre" else machine.ls.relief
    outcome = [np.asarray(x) for x in jax.jit(jax.vmap(episode))(keys)]
    return [*outcome, float(np.min(np.asarray(relief.p_crack)))]  # the lowest setting limits


def test_no_nan_or_inf(random_episodes):
    assert np.all(random_episodes[0])


def test_no_pressure_below_vapour(random_episodes, machine):
    assert np.min(random_episodes[1]) >= machine.fluid.p_vapour


def test_gallery_stays_under_relief_setting(random_episodes):
    assert np.max(random_episodes[2]) <= random_episodes[5] + RELIEF_TOLERANCE


def test_ledger_closes_under_random_inputs(random_episodes):
    _, _, _, energy_in, residual, _ = random_episodes
    assert np.max(np.abs(residual) / energy_in) < LEDGER_CLOSURE
