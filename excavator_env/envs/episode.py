"""One whole episode of the functional core under a controller, recorded step by step.

The task layer's closed loop for evaluation: the env's own ``reset`` and ``step`` (so the
reward, the terminal rule and the ledger are the env's), one ``lax.scan`` over the cycle, pure
in every argument (vmap over params or controllers). A controller is a pair
``act(carry, obs) -> (action, carry)`` and its first carry, like the ``init``/``update`` pairs
of :mod:`controllers`. The scan runs every row of the reference (the cycle, or a cycle padded
into a batch of longer ones); steps after the episode's end are masked (``alive``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
from jax import Array
from jax import numpy as jnp

from excavator_env.envs.core import EnvParams, Excavator, command, episode_machine

Act = Callable[[Any, Array], tuple[Array, Any]]


def run_episode(
    env: Excavator, params: EnvParams, key: Array, act: Act, carry0: Any
) -> dict[str, Any]:
    """The episode from ``reset(key, params)`` under ``act``, with every step recorded.

    Returns a dict of arrays with a leading ``n_steps`` axis (the cycle's control steps):
    ``reward``, ``terminated``, ``truncated``, ``alive`` (the step was taken: it is before or at
    the episode's end), the applied ``spool_cmd`` (3,), the operator's ``operator_spool`` (3,)
    it was observed beside, the drive ``speed`` [rad/s],
    ``ledger_step`` and ``reward_terms``
    (dicts), and the circuit's outputs after the step (``x``, ``p_pump``, ...; SI, absolute
    pressures); and ``return`` (), the episode's undiscounted return.
    """
    obs0, state0 = env.reset(key, params)

    def one_step(loop, _):
        obs, state, carry, alive = loop
        action, carry = act(carry, obs)
        spool = command(env, params, state, action).spool
        obs, state, reward, terminated, truncated, info = env.step(None, state, action, params)
        record = {
            **env.circuit.outputs(episode_machine(params, state), state.plant),
            "spool_cmd": spool,
            "operator_spool": state.operator_spool,
            "speed": state.plant.speed,
            "reward": reward,
            "terminated": terminated,
            "truncated": truncated,
            "alive": alive,
            "ledger_step": info.ledger_step,
            "reward_terms": info.reward_terms,
        }
        return (obs, state, carry, alive & ~(terminated | truncated)), record

    n = params.x_ref.shape[0]
    loop0 = (obs0, state0, carry0, jnp.asarray(True))
    _, series = jax.lax.scan(one_step, loop0, None, length=n)
    series["return"] = jnp.sum(jnp.where(series["alive"], series["reward"], 0.0))
    return series


def stateless(policy: Callable[[Array], Array]) -> tuple[Act, None]:
    """A controller of the observation alone, ``policy(obs) -> action``, as ``(act, carry0)``."""
    return (lambda carry, obs: (policy(obs), carry)), None
