"""A stable-baselines3 ``VecEnv`` over the same batched step as the Gymnasium vector env.

SB3 autoresets in the same step and reports the last observation in
``infos[i]["terminal_observation"]``, with ``infos[i]["TimeLimit.truncated"]`` for a cycle's
end, and ``infos[i]["episode"]`` as ``VecMonitor`` would. Usable as
``make_vec_env("excavator_env/Excavator-v0", n_envs=N, vec_env_cls=ExcavatorVecEnv,
env_kwargs={...})``: the env factories are called once to read the configuration.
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
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from excavator_env.envs.gym_env import ExcavatorEnv, batched_functions, check_actions


class ExcavatorVecEnv(VecEnv):
    """``len(env_fns)`` (or ``num_envs``) excavators in one jitted batched step."""

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]] | None = None,
        env: ExcavatorEnv | None = None,
        num_envs: int | None = None,
    ) -> None:
        if env is None:
            if not env_fns:
                raise ValueError("env_fns or env: give the env factories or one ExcavatorEnv")
            env = env_fns[0]().unwrapped
            num_envs = len(env_fns)
        if not isinstance(env, ExcavatorEnv):
            raise ValueError(f"env: an ExcavatorEnv is needed, got {type(env).__name__}")
        self.core, self.params = env.core, env.params  # compiled into the step: read only
        self.render_mode = None  # read by VecEnv.__init__ through get_attr
        super().__init__(num_envs or 1, env.observation_space, env.action_space)
        self._batched = batched_functions(
            self.core, self.params, self.num_envs, AutoresetMode.SAME_STEP
        )
        self._carry = None
        self._actions = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=int)
        self._start = time.time()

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
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done):
            infos[i] = {
                "terminal_observation": final[i],
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                "episode": {
                    "r": float(self._returns[i]),
                    "l": int(self._lengths[i]),
                    "t": round(time.time() - self._start, 6),
                },
            }
            self._returns[i], self._lengths[i] = 0.0, 0
        return obs, reward, done, infos

    def close(self) -> None:
        self._carry = None

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = getattr(self, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"set_attr({attr_name!r}): the envs share one params pytree; "
                             "build a new ExcavatorVecEnv instead")  # fmt: skip

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        raise AttributeError(f"env_method({method_name!r}): the batched envs have no methods")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
