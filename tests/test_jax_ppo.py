"""jax_ppo's seeds in one program: each seed trains as it would alone."""

import jax
import jax.numpy as jnp
import numpy as np

from excavator_env.envs.core import Excavator
from experiments.trainers.jax_ppo import PPOSettings, make_trainer

# [-] float32: the controller multiplies the blind entry by a zero weight, the actor by a zero input
EXPORT_RTOL = 1e-6

# Seed i of an S-seed program and seed i alone differ only in how XLA batches the same sums.
SEED_BATCH_RTOL = 1e-4
SEED_BATCH_ATOL = 1e-6
SMALL = PPOSettings(num_envs=8, n_steps=8, n_epochs=2, n_minibatches=2, hidden=(16, 16),
                    activation="tanh")  # fmt: skip


def test_each_seed_of_a_seed_batch_trains_as_it_would_alone():
    core = Excavator.make("jcb_micro", "open_centre", "jcmas_digging", action_mode="pump")
    seeds = jnp.asarray([3, 7], jnp.uint32)
    batched = make_trainer(core, core.default_params, SMALL, 2, 2)
    together, _ = batched.period(batched.init(seeds))
    alone = make_trainer(core, core.default_params, SMALL, 1, 2)
    for i in range(2):
        single, _ = alone.period(alone.init(seeds[i : i + 1]))
        pairs = zip(jax.tree.leaves(together.agent), jax.tree.leaves(single.agent), strict=True)
        for a, b in pairs:
            np.testing.assert_allclose(a[i], b[0], rtol=SEED_BATCH_RTOL, atol=SEED_BATCH_ATOL)
    first = jax.tree.leaves(together.agent)[0]
    assert not np.allclose(first[0], first[1])  # the seeds are not one run twice


def test_an_actor_blind_to_the_phase_ships_a_policy_that_ignores_it():
    """``actor_sees_phase: false``: the actor's mean does not move with the cycle's phase, the
    critic's value does, and the shipped controller is the actor's own function."""
    from controllers import policy
    from excavator_env.envs.core import OBS_CYCLE_PHASE, OBS_SIZE
    from experiments.trainers.jax_ppo import ObsStats, _apply, make_agent, policy_params

    s = PPOSettings(actor_sees_phase=False)
    agent = make_agent(jax.random.key(0), OBS_SIZE, 4, s)
    stats = ObsStats(jnp.zeros(OBS_SIZE), jnp.ones(OBS_SIZE), jnp.asarray(1.0))
    obs = jax.random.uniform(jax.random.key(1), (OBS_SIZE,), minval=-1.0, maxval=1.0)
    early, late = obs.at[OBS_CYCLE_PHASE].set(0.1), obs.at[OBS_CYCLE_PHASE].set(0.9)
    (mean_early, value_early), (mean_late, value_late) = _apply(agent, early), _apply(agent, late)
    np.testing.assert_array_equal(mean_early, mean_late)
    assert value_early != value_late
    controller = policy_params(s, agent, stats)
    for o, mean in ((early, mean_early), (late, mean_late)):
        action, _ = policy.update(controller, None, o)
        np.testing.assert_allclose(action, jnp.clip(mean, -1.0, 1.0), rtol=EXPORT_RTOL)
