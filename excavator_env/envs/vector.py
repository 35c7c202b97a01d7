"""Batched episodes with resets fused into the step: the functional core over ``num_envs``.

The task layer's vector loop, shared by the Gymnasium and SB3 shells and by the JAX trainer:
pure functions of ``(carry, actions, params)``, jit- and scan-able. A reset is computed only for
the envs that need one (a third of a step each), in ``num_envs / RESET_SLOT_SHARE`` slots, or
for every env in the rare steps where more need one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
from jax import numpy as jnp

from excavator_env.envs.core import Excavator

RESET_SLOT_SHARE = 16  # a vector step resets up to num_envs / 16 envs alone (random actions at
# 1,024 envs end 9 episodes a step on average, 34 at the 90th percentile), more all at once


class Autoreset(NamedTuple):
    """``reset(chains, params) -> (obs, carry)`` and ``step(carry, actions, params) -> (obs,
    carry, reward, terminated, truncated, info)``, every output with a leading ``num_envs``
    axis; the carry holds each env's key chain (raw uint32 pairs), state and whether its last
    step ended an episode. ``info`` is the core's as a dict; with ``same_step`` it also holds
    ``final_obs`` (every env's observation before any reset) and ``_final_obs`` (which ended)."""

    reset: Callable
    step: Callable


def autoreset_functions(
    core: Excavator, num_envs: int, same_step: bool, per_env: Any = False
) -> Autoreset:
    """The batched reset and step of ``num_envs`` envs of ``core``.

    ``same_step``: an ending step returns the next episode's first observation (SB3, SAME_STEP);
    otherwise the step after it resets that env, ignores its action and returns no reward
    (Gymnasium's NEXT_STEP). ``per_env``: True, every params leaf carries a leading
    ``num_envs`` axis; False or None, none does; or a pytree of ``vmap`` axes, 0 for the leaves
    that do and None for the shared ones (:func:`excavator_env.envs.motions.reference_axes`).
    """
    p_axis = (0 if per_env else None) if isinstance(per_env, bool) else per_env

    def picked(params, envs):
        """The params of the envs ``envs`` (indices)."""
        if p_axis is None:
            return params
        if isinstance(p_axis, int):
            return jax.tree.map(lambda x: jnp.asarray(x)[envs], params)
        return jax.tree.map(lambda axis, x: x if axis is None else jnp.asarray(x)[envs],
                            p_axis, params, is_leaf=lambda x: x is None)  # fmt: skip

    def fresh_one(chain, p):
        chain_next, key = jax.random.split(chain)
        return (chain_next, *core.reset(key, p))

    def reset_one(chain, p):
        chain, obs, state = fresh_one(chain, p)
        return obs, (chain, state, jnp.asarray(False))

    def step_one(state, action, p):
        obs, state, reward, terminated, truncated, info = core.step(None, state, action, p)
        return obs, state, reward, terminated, truncated, info._asdict()

    batched_step = jax.vmap(step_one, in_axes=(0, 0, p_axis))
    batched_fresh = jax.vmap(fresh_one, in_axes=(0, p_axis))
    slots = max(1, num_envs // RESET_SLOT_SHARE)

    def with_resets(params, envs, chain, obs, stepped):
        """Fresh episodes for the envs ``envs`` (indices; ``num_envs`` marks an unused one)."""
        safe = jnp.minimum(envs, num_envs - 1)
        chain_next, new_obs, fresh = batched_fresh(chain[safe], picked(params, safe))

        def put(full, part):
            return full.at[envs].set(part, mode="drop")

        return put(chain, chain_next), put(obs, new_obs), jax.tree.map(put, stepped, fresh)

    def step(carry, actions, params):
        chain, state, ended = carry
        obs, stepped, reward, terminated, truncated, info = batched_step(state, actions, params)
        done = terminated | truncated
        # NEXT_STEP resets the envs whose last step ended an episode; SAME_STEP those ending now
        pick = ended if not same_step else done

        def select(a, b):
            return jnp.where(jnp.reshape(pick, pick.shape + (1,) * (a.ndim - 1)), a, b)

        # a reset costs about a third of a step: compute it only for the envs that need one, in
        # `slots` slots, or for every env in the rare steps where more need one
        count = jnp.sum(pick)
        few = jnp.nonzero(pick, size=slots, fill_value=num_envs)[0]
        every = jnp.where(pick, jnp.arange(num_envs), num_envs)
        branch = jnp.where(count == 0, 0, jnp.where(count <= slots, 1, 2))
        chain, out_obs, state = jax.lax.switch(
            branch,
            [
                lambda: (chain, obs, stepped),
                lambda: with_resets(params, few, chain, obs, stepped),
                lambda: with_resets(params, every, chain, obs, stepped),
            ],
        )
        if not same_step:
            # the resetting envs ignore their action: no reward, no flags, an empty step's info
            reward = jnp.where(pick, 0.0, reward)
            terminated, truncated = terminated & ~pick, truncated & ~pick
            info = jax.tree.map(lambda x: select(jnp.zeros_like(x), x), info)
            return out_obs, (chain, state, done & ~pick), reward, terminated, truncated, info
        info = {**info, "final_obs": obs, "_final_obs": done}
        return out_obs, (chain, state, jnp.zeros_like(done)), reward, terminated, truncated, info

    batched_reset = jax.vmap(reset_one, in_axes=(0, p_axis))
    return Autoreset(batched_reset, step)
