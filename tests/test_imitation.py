"""jax_ppo's warm start (experiments/trainers/imitation.py): the teacher runs on what the policy
observes, the fit reproduces its actions, the critic's targets are discounted returns, a student
drives the DAgger rounds while the teacher labels."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.envs.core import OBS_PUMP_PRESSURE, OBS_SIZE, Excavator
from experiments.trainers.imitation import (
    RETURN_HORIZON,
    Student,
    _returns,
    collect,
    fit,
    teacher,
)
from experiments.trainers.jax_ppo import ObsStats, PPOSettings, make_agent

SMALL = PPOSettings(num_envs=4, hidden=(32, 32), reward_scale=0.5)
FIT_SHARE = 0.1  # [-] the fit leaves at most this share of the teacher's action variance
GEOMETRIC_RTOL = 1e-5  # [-] float32 sum of 400 terms
KEY = jax.random.PRNGKey(0)  # the PID episodes', the agents' and the fit's


def test_a_teacher_without_a_pump_law_on_the_circuit_is_named():
    core = Excavator.make("jcb_micro", "electro_hydraulic", "jcmas_digging", action_mode="pump")
    with pytest.raises(ValueError, match=r"imitate\.teacher: 'classic_load_sensing' has no pump"):
        teacher(core, core.default_params, "classic_load_sensing")


PUMP_ENTRY_ATOL = 1e-6  # [-] the teacher's pump entry is float32, the expected value float64


def test_an_open_centre_teacher_holds_its_drive_speed():
    """``tuned_drive_speed``'s speed as the env's pump entry (its tuned value from
    baselines/tuned.json); a learned strategy is never a teacher."""
    from baselines.tuned import load_tuned

    core = Excavator.make("jcb_micro", "open_centre", "jcmas_digging", action_mode="pump")
    params = core.default_params
    act, carry0 = teacher(core, params, "tuned_drive_speed")
    drive = params.machine.drive
    speed = load_tuned("tuned_drive_speed", "jcb_micro").value
    action, _ = act(carry0, jnp.zeros(OBS_SIZE))
    assert float(action[0]) == pytest.approx(
        2.0 * (speed - drive.speed_min) / (drive.speed_max - drive.speed_min) - 1.0,
        abs=PUMP_ENTRY_ATOL,
    )
    with pytest.raises(ValueError, match=r"'learned_drive_speed' has no pump command"):
        teacher(core, params, "learned_drive_speed")


def test_the_critic_targets_are_discounted_returns():
    n = RETURN_HORIZON + 100
    data = {"reward": jnp.ones((n, 2)), "done": jnp.zeros((n, 2), bool).at[9, 1].set(True)}
    ret = np.asarray(_returns(SMALL, data))
    geometric = SMALL.reward_scale * (1.0 - SMALL.gamma**n) / (1.0 - SMALL.gamma)
    assert ret[0, 0] == pytest.approx(geometric, rel=GEOMETRIC_RTOL)
    ten = SMALL.reward_scale * (1.0 - SMALL.gamma**10) / (1.0 - SMALL.gamma)
    assert ret[0, 1] == pytest.approx(ten, rel=GEOMETRIC_RTOL)  # the episode ends at step 9


@pytest.fixture(scope="module")
def pid_episodes():
    """The PID's own episodes (4 envs, the return horizon and 40 steps) with what made them,
    and the compiled collection, which the student's episodes reuse in shape."""
    core = Excavator.make("jcb_micro", "electro_hydraulic", "jcmas_digging", action_mode="pump")
    params = core.default_params
    act, carry0 = teacher(core, params, "pump_margin_pid")
    run = jax.jit(collect, static_argnums=(0, 2, 5, 6))
    args = (core, params, act, carry0, KEY, 4, RETURN_HORIZON + 40)
    return args, run, run(*args)


def test_the_fitted_actor_reproduces_the_teachers_displacement(pid_episodes):
    _, _, data = pid_episodes
    actions = np.asarray(data["action"][:40])
    assert np.all((actions >= -1.0) & (actions <= 1.0)) and np.std(actions) > 0.05
    agent = make_agent(KEY, data["obs"].shape[-1], 1, SMALL)
    _, _, losses = fit(SMALL, agent, data, 300, KEY)
    assert losses["actor_mse"] < FIT_SHARE * np.var(actions)


def test_a_student_drives_while_the_teacher_labels(pid_episodes):
    """DAgger's collection: a student that holds the pump at zero displacement (action -1) drives
    the envs, so the pump's pressure falls below the teacher's run; the labels are the PID's,
    which calls for more flow there than on its own run (so they are not the student's -1)."""
    args, run, own = pid_episodes
    agent = make_agent(KEY, OBS_SIZE, 1, SMALL)
    head = agent.actor[-1]
    off = eqx.tree_at(lambda a: (a.actor[-1].weight, a.actor[-1].bias), agent,
                      (jnp.zeros_like(head.weight), jnp.full_like(head.bias, -1.0)))  # fmt: skip
    student = Student(off, ObsStats(jnp.zeros(OBS_SIZE), jnp.ones(OBS_SIZE), jnp.ones(())), SMALL)
    driven = run(*args, student)
    assert np.mean(driven["obs"][10:, :, OBS_PUMP_PRESSURE]) < np.mean(
        own["obs"][10:, :, OBS_PUMP_PRESSURE]
    )
    labels = np.asarray(driven["action"][10:])
    assert np.mean(labels) > np.mean(np.asarray(own["action"][10:]))
