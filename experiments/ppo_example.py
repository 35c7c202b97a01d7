"""PPO (stable-baselines3) on the batched SB3 VecEnv: a short training run, its learning curve and
the ledger of one evaluation episode.

    python experiments/ppo_example.py --timesteps 50000 --out docs/figures

The agent commands the open-centre drive speed of ``jcb_micro`` (``action_mode="pump"``) while
the operator tracks ``jcmas_digging``. Writes ``ppo_learning_curve.png`` and
``ppo_episode_ledger.png`` and prints the episode's ledger against the nominal-speed baseline.
"""

import argparse
import os

import matplotlib
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import excavator_env  # noqa: F401  (registers the env id)
from excavator_env.energy import LOSS_KEYS
from excavator_env.envs import ENV_ID
from excavator_env.envs.gym_env import ExcavatorEnv
from excavator_env.envs.sb3 import ExcavatorVecEnv

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ENV_KWARGS = {"machine": "jcb_micro", "circuit": "open_centre", "action_mode": "pump"}
N_ENVS = 16
SEED = 0


class EpisodeLog(BaseCallback):
    """Collects (timestep, episode return) from the VecEnv's ``episode`` infos."""

    def __init__(self) -> None:
        super().__init__()
        self.points: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.points.append((self.num_timesteps, info["episode"]["r"]))
        return True


def evaluate(policy) -> dict[str, float]:
    """The ledger [J] of one episode from seed 0; ``policy(obs)`` returns the action."""
    env = ExcavatorEnv(**ENV_KWARGS)
    obs, _ = env.reset(seed=SEED)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
    return info["ledger"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=50_000)
    parser.add_argument("--out", default="docs/figures")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    venv = make_vec_env(ENV_ID, n_envs=N_ENVS, vec_env_cls=ExcavatorVecEnv, seed=SEED,
                        env_kwargs=ENV_KWARGS)  # fmt: skip
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=512, seed=SEED, device="cpu")
    log = EpisodeLog()
    model.learn(total_timesteps=args.timesteps, callback=log)

    steps, returns = np.array(log.points).T
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(steps, returns, ".", alpha=0.5, label="episode")
    # the batched envs end their episodes together: one mean per batch of episodes
    at, index = np.unique(steps, return_inverse=True)
    ax.plot(at, np.bincount(index, returns) / np.bincount(index), "-o", label="mean per batch")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title("PPO on jcb_micro / open_centre / pump (drive speed)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "ppo_learning_curve.png"), dpi=120)
    plt.close(fig)

    learned = evaluate(lambda obs: model.predict(obs, deterministic=True)[0])
    drive = ExcavatorEnv(**ENV_KWARGS).params.machine.drive
    span = drive.speed_max - drive.speed_min
    nominal_action = 2.0 * (drive.speed_nominal - drive.speed_min) / span - 1.0
    nominal = evaluate(lambda obs: np.array([nominal_action], np.float32))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    x = np.arange(len(LOSS_KEYS))
    ax.bar(x - 0.2, [nominal[k] / 1e3 for k in LOSS_KEYS], 0.4, label="nominal speed")
    ax.bar(x + 0.2, [learned[k] / 1e3 for k in LOSS_KEYS], 0.4, label="PPO")
    ax.set_xticks(x, LOSS_KEYS, rotation=20)
    ax.set_ylabel("energy [kJ]")
    ax.set_title("ledger of one jcmas_digging episode")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "ppo_episode_ledger.png"), dpi=120)
    plt.close(fig)
    for name, ledger in (("nominal speed", nominal), ("PPO", learned)):
        losses = ", ".join(f"{k} {ledger[k]:.0f}" for k in LOSS_KEYS)
        print(f"{name}: input {ledger['input']:.0f} J; {losses}")


if __name__ == "__main__":
    main()
