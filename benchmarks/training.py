"""Env steps per second of training (collection plus updates) for jax_ppo and sb3_ppo at identical
hyperparameters, and jax_ppo's seeds in one vmapped program.

    python benchmarks/training.py --out benchmarks/training.json

1,024 envs, 32 steps per env per update, 4 epochs, 8 minibatches, 64x64 tanh MLPs, on
jcb_micro / open_centre / pump (the shipped training config's task), sim_dt 2 ms; then jax_ppo's
1 and 4 seeds at 64 envs each. Each figure is the median of REPEATS timed runs after a warm-up
run that compiles (jax) or allocates (SB3).
"""

import argparse
import json
import platform
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

from excavator_env.envs.core import Excavator
from experiments.trainers.jax_ppo import PPOSettings, make_trainer

SCHEMA = "excavator-gym/training/v1"
REPEATS = 3
ITERATIONS = 2  # PPO iterations per timed run
TASK = {"machine": "jcb_micro", "circuit": "open_centre", "cycle": "jcmas_digging",
        "action_mode": "pump"}  # fmt: skip
HYPER = {"num_envs": 1024, "n_steps": 32, "n_epochs": 4, "n_minibatches": 8,
         "hidden": [64, 64], "activation": "tanh"}  # fmt: skip
SMALL_ENVS = 64  # envs per seed where one seed cannot keep 2 cores busy


def _timed(run) -> tuple[float, float]:
    """(wall s, process CPU s / wall s) of one call: a CPU share near the core count means the
    run already keeps every core busy, so more seeds can only add wall time."""
    start, cpu = time.perf_counter(), time.process_time()
    run()
    wall = time.perf_counter() - start
    return wall, (time.process_time() - cpu) / wall


def _medians(runs: list[tuple[float, float]]) -> tuple[float, float]:
    """Median wall [s] and median cores busy of ``_timed`` runs."""
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def jax_ppo(n_seeds: int, num_envs: int) -> tuple[float, float, float]:
    """(env steps/s over all seeds, median wall s of one run, median cores busy) of jax_ppo with
    ``num_envs`` envs per seed."""
    core = Excavator.make(**TASK)
    hyper = {**HYPER, "num_envs": num_envs, "hidden": tuple(HYPER["hidden"])}
    settings = PPOSettings(**hyper)
    trainer = make_trainer(core, core.default_params, settings, n_seeds, ITERATIONS)
    state = trainer.init(jnp.arange(n_seeds, dtype=jnp.uint32))
    state, _ = trainer.period(state)  # compile
    jax.block_until_ready(state)

    def run() -> None:
        nonlocal state
        state, metrics = trainer.period(state)
        jax.block_until_ready((state, metrics))

    wall, cores = _medians([_timed(run) for _ in range(REPEATS)])
    return n_seeds * ITERATIONS * settings.steps_per_iteration / wall, wall, cores


def sb3_ppo() -> tuple[float, float, float]:
    """(env steps/s, median wall s of one run, median cores busy) of SB3's PPO on the batched
    ExcavatorVecEnv."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from excavator_env.envs.gym_env import ExcavatorEnv
    from excavator_env.envs.sb3 import ExcavatorVecEnv

    venv = VecNormalize(ExcavatorVecEnv(env=ExcavatorEnv(**TASK), num_envs=HYPER["num_envs"]))
    steps = HYPER["num_envs"] * HYPER["n_steps"]
    batch = steps // HYPER["n_minibatches"]
    model = PPO("MlpPolicy", venv, n_steps=HYPER["n_steps"], batch_size=batch,
                n_epochs=HYPER["n_epochs"], seed=0, device="cpu",
                policy_kwargs={"net_arch": {"pi": HYPER["hidden"], "vf": HYPER["hidden"]},
                               "activation_fn": torch.nn.Tanh})  # fmt: skip
    model.learn(steps)  # warm-up
    wall, cores = _medians(
        [
            _timed(lambda: model.learn(ITERATIONS * steps, reset_num_timesteps=False))
            for _ in range(REPEATS)
        ]
    )
    return ITERATIONS * steps / wall, wall, cores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/training.json")
    args = parser.parse_args()
    results = []
    walls = {}
    n = HYPER["num_envs"]
    # the comparison at the 1,024 envs; then the seed axis where one seed leaves cores idle
    runs = (("jax_ppo", 1, n, lambda: jax_ppo(1, n)), ("jax_ppo", 4, n, lambda: jax_ppo(4, n)),
            ("sb3_ppo", 1, n, sb3_ppo),
            ("jax_ppo", 1, SMALL_ENVS, lambda: jax_ppo(1, SMALL_ENVS)),
            ("jax_ppo", 4, SMALL_ENVS, lambda: jax_ppo(4, SMALL_ENVS)))  # fmt: skip
    for name, seeds, num_envs, run in runs:
        rate, wall, cores = run()
        walls[name, seeds, num_envs] = wall
        results.append({"algorithm": name, "num_envs": num_envs, "seeds": seeds,
                        "env_steps_per_s": round(rate, 1), "wall_s_per_run": round(wall, 3),
                        "cores_busy": round(cores, 2),
                        "steps_per_run": seeds * ITERATIONS * num_envs * HYPER["n_steps"],
                        "hyperparameters": {**HYPER, "num_envs": num_envs}})  # fmt: skip
        print(
            f"{name} x {seeds} seed(s) x {num_envs} envs: {rate:,.0f} env steps/s "
            f"({wall:.2f} s a run, {cores:.2f} cores busy)",
            flush=True,
        )
    report = {
        "schema": SCHEMA, "sim_dt": 0.002, "control_dt": 0.02, "task": TASK, "results": results,
        "four_seeds_over_one_wall": round(walls["jax_ppo", 4, n] / walls["jax_ppo", 1, n], 3),
        "four_seeds_over_one_wall_small": round(
            walls["jax_ppo", 4, SMALL_ENVS] / walls["jax_ppo", 1, SMALL_ENVS], 3
        ),
        "hardware": {"machine": platform.machine(), "processor": platform.processor(),
                     "cpus": __import__("os").cpu_count(), "jax_backend": jax.default_backend()},
        "versions": {"jax": jax.__version__, "numpy": np.__version__},
    }  # fmt: skip
    with open(args.out, "w") as fh:
        json.dump(report, fh, indent=2)
    print(
        f"4 seeds / 1 seed wall: {report['four_seeds_over_one_wall']} at {n} envs, "
        f"{report['four_seeds_over_one_wall_small']} at {SMALL_ENVS}; written {args.out}"
    )


if __name__ == "__main__":
    main()
