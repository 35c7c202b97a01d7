"""stable-baselines3 PPO and SAC through :class:`excavator_env.envs.sb3.ExcavatorVecEnv`.

Observations and rewards pass ``VecNormalize``, whose statistics are saved beside the model
(``DIR/sb3/model.zip``, ``DIR/sb3/vecnormalize.pkl``, for ``--resume``); TensorBoard through
SB3's own logger under ``DIR/tb/``. At each evaluation the policy is exported to the checkpoint
format of :mod:`controllers.policy` (the actor's layers and the ``VecNormalize`` observation
statistics) and evaluated as JAX, as the benchmark runs it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize
from tqdm import tqdm

from controllers import policy
from excavator_env.envs.gym_env import ExcavatorEnv
from excavator_env.envs.sb3 import ExcavatorVecEnv, LedgerCallback
from experiments.train import (
    CHECKPOINT_DIR,
    env_and_params,
    evaluate_checkpoint,
    evaluation_scalars,
    keep_if_best,
    save_and_evaluate,
)
from experiments.train_config import TrainConfig

ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}
SB3_DIR = "sb3"


def _linears(modules: list[torch.nn.Module]) -> list[torch.nn.Linear]:
    return [m for module in modules for m in module.modules() if isinstance(m, torch.nn.Linear)]


def export_policy(model: PPO | SAC, normalize: VecNormalize, activation: str):
    """The deterministic actor of an SB3 model as :class:`controllers.policy.PolicyParams`: PPO's
    policy network and action head (its mean, clipped), or SAC's latent network and mean head
    (squashed by tanh), behind VecNormalize's observation statistics."""
    if isinstance(model, PPO):
        layers = _linears([model.policy.mlp_extractor.policy_net, model.policy.action_net])
        output = "clip"
    else:
        layers = _linears([model.actor.latent_pi, model.actor.mu])
        output = "tanh"
    rms = normalize.obs_rms
    return policy.PolicyParams(
        weights=tuple(np.asarray(x.weight.detach().numpy().T, np.float32) for x in layers),
        biases=tuple(np.asarray(x.bias.detach().numpy(), np.float32) for x in layers),
        obs_mean=np.asarray(rms.mean, np.float32), obs_var=np.asarray(rms.var, np.float32),
        activation=activation, output=output, obs_clip=float(normalize.clip_obs),
        obs_epsilon=float(normalize.epsilon),
    )  # fmt: skip


class _Progress(BaseCallback):
    """A tqdm bar, and every ``eval_every`` steps: export, evaluate, log, save."""

    def __init__(
        self, config: TrainConfig, out_dir: str, sha: str, env: tuple,
        on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:  # fmt: skip
        super().__init__()
        self.config, self.out_dir, self.sha = config, out_dir, sha
        self.on_evaluation = on_evaluation
        self.core, self.evaluation = env
        self.next_eval = 0
        self.record: dict[str, Any] | None = None
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        # SB3 runs whole rollouts (PPO: n_steps x num_envs; SAC: one step of every env)
        chunk = getattr(self.model, "n_steps", 1) * self.training_env.num_envs
        total = math.ceil(self.locals["total_timesteps"] / chunk) * chunk
        self.bar = tqdm(total=total, initial=self.model.num_timesteps, unit="step",
                        unit_scale=True, desc=self.config.algorithm.name)  # fmt: skip
        self.next_eval = self.model.num_timesteps + self.config.train.eval_every

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        if self.model.num_timesteps >= self.next_eval:
            self.checkpoint()
            self.next_eval += self.config.train.eval_every
        return True

    def checkpoint(self) -> None:
        normalize = self.model.get_vec_normalize_env()
        params = export_policy(self.model, normalize, self.config.algorithm.activation)
        self.record = save_and_evaluate(self.config, self.out_dir, (self.core, self.evaluation),
                                        self.sha, params, self.model.num_timesteps)  # fmt: skip
        kept = keep_if_best(self.out_dir, self.record)
        for key, value in {**evaluation_scalars(self.record), "eval/kept_as_best": kept}.items():
            self.model.logger.record(key, float(value))
        self.model.logger.dump(self.model.num_timesteps)
        os.makedirs(os.path.join(self.out_dir, SB3_DIR), exist_ok=True)
        self.model.save(os.path.join(self.out_dir, SB3_DIR, "model.zip"))
        normalize.save(os.path.join(self.out_dir, SB3_DIR, "vecnormalize.pkl"))
        if self.on_evaluation is not None:
            self.on_evaluation(self.record)

    def _on_training_end(self) -> None:
        self.bar.close()


def _model(config: TrainConfig, venv: VecNormalize, out_dir: str) -> PPO | SAC:
    hp = config.algorithm.model_dump(exclude={"name", "hidden", "activation", "log_std_init"})
    common = {"seed": config.train.seed, "device": "cpu", "verbose": 0,
              "tensorboard_log": os.path.join(out_dir, "tb")}  # fmt: skip
    act = ACTIVATIONS[config.algorithm.activation]
    hidden = list(config.algorithm.hidden)
    if config.algorithm.name == "sb3_ppo":
        kwargs = {"net_arch": {"pi": hidden, "vf": hidden}, "activation_fn": act,
                  "log_std_init": config.algorithm.log_std_init}  # fmt: skip
        return PPO("MlpPolicy", venv, policy_kwargs=kwargs, **hp, **common)
    kwargs = {"net_arch": hidden, "activation_fn": act}
    return SAC("MlpPolicy", venv, policy_kwargs=kwargs, **hp, **common)


def train_sb3(
    config: TrainConfig, out_dir: str, sha: str, resume: bool,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Train ``sb3_ppo`` or ``sb3_sac``; returns the final checkpoint's evaluation record
    (``on_evaluation`` as :func:`experiments.train.train`'s)."""
    core, training, evaluation = env_and_params(config)
    env = ExcavatorEnv(**config.env_kwargs())
    env.set_params(training)
    vec = ExcavatorVecEnv(env=env, num_envs=config.train.num_envs)
    vec.seed(config.train.seed)
    saved = os.path.join(out_dir, SB3_DIR)
    gamma = config.algorithm.gamma
    if resume:
        venv = VecNormalize.load(os.path.join(saved, "vecnormalize.pkl"), vec)
        algo = PPO if config.algorithm.name == "sb3_ppo" else SAC
        model = algo.load(os.path.join(saved, "model.zip"), env=venv, device="cpu",
                          tensorboard_log=os.path.join(out_dir, "tb"))  # fmt: skip
    else:
        venv = VecNormalize(vec, gamma=gamma)
        model = _model(config, venv, out_dir)
    progress = _Progress(config, out_dir, sha, (core, evaluation), on_evaluation)
    remaining = config.train.total_steps - (model.num_timesteps if resume else 0)
    if remaining <= 0:  # resumed a finished run: evaluate what it saved
        directory = os.path.join(out_dir, CHECKPOINT_DIR)
        return evaluate_checkpoint(config, directory, core, evaluation, sha)
    # the training episodes' ledger by category beside SB3's own scalars in TensorBoard
    model.learn(total_timesteps=remaining, callback=[progress, LedgerCallback()],
                tb_log_name="sb3", reset_num_timesteps=not resume)  # fmt: skip
    progress.checkpoint()
    return progress.record
