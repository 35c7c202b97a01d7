"""A stable-baselines3 ``VecEnv`` over the same batched step as the Gymnasium vector env.

SB3 autoresets in the same step and reports the last observation in
``infos[i]["terminal_observation"]``, with ``infos[i]["TimeLimit.truncated"]`` for a cycle's
end, and ``infos[i]["episode"]`` as ``Monitor`` would. The step that ends an episode also carries
its ledger by category as flat keys, ``infos[i]["ledger/<key>"]`` [J] (``LEDGER_INFO_KEYS``),
for ``VecMonitor(info_keywords=...)`` and :class:`LedgerCallback`; ``step_infos=True`` adds every
step's ``reward_terms``, ``ledger_step`` and ``residual`` (a cost: docs/environments.md). Usable as
``make_vec_env("excavator_env/Excavator-v0", n_envs=N, vec_env_cls=ExcavatorVecEnv,
env_kwargs={...})``: the first env factory is called once to read the configuration, and where
it wraps the env in SB3's ``Monitor`` with a file, the episodes are written there.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import jax
import numpy as np
from gymnasium.vector import AutoresetMode
from jax import numpy as jnp
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import is_wrapped, unwrap_wrapper
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from excavator_env.envs.gym_env import (
    LEDGER_INFO_KEYS,
    ExcavatorEnv,
    batched_functions,
    check_actions,
)

# what env_method runs: set_params on every env (the batch shares one params pytree), and the
# read-only wrapper queries on the first env's wrappers (every env is built alike)
SHARED_METHODS = ("set_params",)
QUERY_METHODS = ("get_wrapper_attr", "has_wrapper_attr")


class ExcavatorVecEnv(VecEnv):
    """``len(env_fns)`` (or ``num_envs``) excavators in one jitted batched step: from SB3's env
    factories, from one :class:`ExcavatorEnv` (``env=``), or from ``num_envs`` and
    ExcavatorEnv's keywords (``ExcavatorVecEnv(num_envs=8, randomisation={...})``).

    ``get_attr`` reads the first env's attributes through its wrappers and ``env_is_wrapped``
    answers for its wrappers, as ``DummyVecEnv`` does (every env is built by the same factory).
    The ``episode`` info is ``Monitor``'s, whether the factory wraps the env in one or not.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]] | None = None,
        env: gym.Env | None = None,
        num_envs: int | None = None,
        step_infos: bool = False,
        **env_kwargs: Any,
    ) -> None:
        if env_kwargs and (env_fns or env is not None):
            raise ValueError(f"{sorted(env_kwargs)}: ExcavatorEnv keywords go with num_envs "
                             "alone, not with env_fns or env")  # fmt: skip
        if env is None and env_fns:
            env = env_fns[0]()
            num_envs = len(env_fns)
        elif env is None:
            if num_envs is None:
                raise ValueError(
                    "env_fns, env or num_envs: give the env factories, one ExcavatorEnv, or "
                    "num_envs and ExcavatorEnv's keywords"
                )
            env = ExcavatorEnv(**env_kwargs)
        if not isinstance(env.unwrapped, ExcavatorEnv):
            raise ValueError(f"env: an ExcavatorEnv is needed, got {type(env.unwrapped).__name__}")
        self._template = env
        self._step_infos = step_infos
        self.core = env.unwrapped.core
        monitor = unwrap_wrapper(env, Monitor)
        self._monitor = monitor if monitor is not None and monitor.results_writer else None
        super().__init__(num_envs or 1, env.observation_space, env.action_space)
        self.render_mode = None  # the batch does not render (make_vec_env asks for rgb_array)
        self._compile(env.unwrapped.params)
        self._carry = None
        self._actions = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=int)
        self._start = time.time()

    def _compile(self, params) -> None:
        self.params = params  # compiled into the step: replace it with env_method("set_params")
        self._batched = batched_functions(self.core, params, self.num_envs,
                                          AutoresetMode.SAME_STEP)  # fmt: skip

    def reset(self) -> np.ndarray:
        seeds = [s if s is not None else int(np.random.default_rng().integers(2**31))
                 for s in self._seeds]  # fmt: skip
        chains = jax.vmap(jax.random.PRNGKey)(jnp.asarray(seeds, dtype=jnp.uint32))
        obs, self._carry = self._batched.reset(chains)
        self._reset_seeds()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return np.array(obs)  # a writable copy: torch refuses read-only buffers

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_actions(actions, (self.num_envs, *self.action_space.shape),
                                      self.core.action_mode)  # fmt: skip

    def step_wait(self):
        if self._carry is None:
            raise RuntimeError("step before reset: call reset() first")
        self._carry, packed = self._batched.step(self._carry, jnp.asarray(self._actions))
        obs, reward, terminated, truncated, info = self._batched.layout.unpack(np.asarray(packed))
        final = info["final_obs"]  # unpack copies: SB3 may write in obs and reward in place
        done = terminated | truncated
        self._returns += reward
        self._lengths += 1
        infos = _step_infos(info, self.num_envs) if self._step_infos else [
            {} for _ in range(self.num_envs)
        ]  # fmt: skip
        ended = np.flatnonzero(done)
        ledgers = {name: info["ledger"][key][ended].tolist()
                   for key, name in LEDGER_INFO_KEYS.items()}  # fmt: skip
        for j, i in enumerate(ended):
            episode = {
                "r": round(float(self._returns[i]), 6),
                "l": int(self._lengths[i]),
                "t": round(time.time() - self._start, 6),
            }
            infos[i].update({
                "terminal_observation": final[i],
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                "episode": episode,
                **{name: values[j] for name, values in ledgers.items()},
            })  # fmt: skip
            if self._monitor is not None:
                row = {**episode, **{k: infos[i].get(k) for k in self._monitor.info_keywords}}
                self._monitor.results_writer.write_row(row)
            self._returns[i], self._lengths[i] = 0.0, 0
        return obs, reward, done, infos

    def close(self) -> None:
        self._carry = None
        self._template.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = self._template.get_wrapper_attr(attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(
            f"set_attr({attr_name!r}): the envs share one compiled step; "
            "replace its params with env_method('set_params', params)"
        )

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        targets = self._get_indices(indices)
        if method_name in SHARED_METHODS:
            if sorted(targets) != list(range(self.num_envs)):
                raise ValueError(f"env_method({method_name!r}): the envs share one params "
                                 "pytree; call it on every env (indices=None)")  # fmt: skip
            self._template.unwrapped.set_params(*args, **kwargs)
            self._compile(self._template.unwrapped.params)
            return [None for _ in targets]
        if method_name in QUERY_METHODS:
            result = getattr(self._template, method_name)(*args, **kwargs)
            return [result for _ in targets]
        raise AttributeError(
            f"env_method({method_name!r}): the batched envs run one compiled step; "
            f"supported: {list(SHARED_METHODS + QUERY_METHODS)}"
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        wrapped = is_wrapped(self._template, wrapper_class)
        return [wrapped for _ in self._get_indices(indices)]


def _step_infos(info: dict[str, Any], num_envs: int) -> list[dict[str, Any]]:
    """Each env's ``reward_terms``, ``ledger_step`` (dicts of floats) and ``residual`` [J]."""
    columns = {group: {k: v.tolist() for k, v in info[group].items()}
               for group in ("reward_terms", "ledger_step")}  # fmt: skip
    residual = info["residual"].tolist()
    return [
        {
            **{group: {k: v[i] for k, v in entries.items()} for group, entries in columns.items()},
            "residual": residual[i],
        }
        for i in range(num_envs)
    ]


class LedgerCallback(BaseCallback):
    """Logs each ended episode's ledger by category, ``ledger/<key>`` [J] averaged over the
    episodes of a logging interval, to SB3's logger (TensorBoard, CSV), from the infos of
    :class:`ExcavatorVecEnv` or a ``DummyVecEnv`` of :class:`ExcavatorEnv` (both give
    ``ledger/<key>`` on an episode's last step)."""

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            for name in LEDGER_INFO_KEYS.values():
                if name in info:
                    self.logger.record_mean(name, info[name])
        return True
