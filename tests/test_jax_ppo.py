"""jax_ppo's seeds in one program: each seed trains as it would alone."""

import jax
import jax.numpy as jnp
import numpy as np

from excavator_env.envs.core import Excavator
from experiments.trainers.jax_ppo import PPOSettings, make_trainer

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
