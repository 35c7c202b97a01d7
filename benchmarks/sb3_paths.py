"""What the RL user's paths cost on this machine (issue 16), written as JSON.

    python benchmarks/sb3_paths.py --out benchmarks/sb3_paths.json

At the package's default step sizes on ``jcb_micro`` / ``open_centre``, ``pump`` mode (the task
of ``experiments/configs/rl_zoo3/ppo.yml``), uniform random actions, each figure the median of
REPEATS timed runs after a warm-up run:

* ``rl_zoo3_dummy`` and ``rl_zoo3_batched``: the VecEnv rl-zoo3 builds, ``make_vec_env`` with
  Monitor-wrapped factories, over ZOO_ENVS envs (the file's ``n_envs``): ``DummyVecEnv``
  (``python -m rl_zoo3.train``) and :class:`ExcavatorVecEnv` (``python -m excavator_env.zoo``);
* ``sb3_vec_env`` at INFO_ENVS envs with ``step_infos`` off and on, and their interleaved
  ratio (per-step info dicts are built in Python);
* ``render_ms``: one ``rgb_array`` frame of the single env, the median of RENDER_FRAMES.
"""

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable

import jax
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

import excavator_env  # noqa: F401  (registers the env id)
from excavator_env.envs import ENV_ID
from excavator_env.envs.core import DEFAULT_CONTROL_DT, DEFAULT_SIM_DT
from excavator_env.envs.gym_env import ExcavatorEnv
from excavator_env.envs.sb3 import ExcavatorVecEnv

SCHEMA = "excavator-gym/sb3-paths/v1"
TASK = {"machine": "jcb_micro", "circuit": "open_centre", "action_mode": "pump"}
REPEATS = 5
ZOO_ENVS, ZOO_STEPS = 8, 100  # [envs], [vector steps per run]
INFO_ENVS, INFO_STEPS = 1024, 10
INTERLEAVED_PAIRS = 5
RENDER_FRAMES = 100


def _rate(vec, steps: int) -> Callable[[], float]:
    """A timed run: env steps per s of ``steps`` vector steps of ``vec``."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, vec.num_envs, 1)).astype(np.float32)

    def run() -> float:
        start = time.perf_counter()
        for action in actions:
            vec.step(action)
        return vec.num_envs * steps / (time.perf_counter() - start)

    return run


def _median(run: Callable[[], float]) -> float:
    run()  # warm-up (compiles)
    return statistics.median(run() for _ in range(REPEATS))


def zoo_paths(log_dir: str) -> list[dict]:
    results = []
    for path, cls in (("rl_zoo3_dummy", DummyVecEnv), ("rl_zoo3_batched", ExcavatorVecEnv)):
        vec = make_vec_env(ENV_ID, n_envs=ZOO_ENVS, vec_env_cls=cls, seed=0, env_kwargs=TASK,
                           monitor_dir=os.path.join(log_dir, path))  # fmt: skip
        vec.reset()
        rate = _median(_rate(vec, ZOO_STEPS))
        results.append({"path": path, "batch": ZOO_ENVS, "env_steps_per_s": rate})
        print(f"{path} {ZOO_ENVS} envs: {rate:,.0f} env steps/s")
    return results


def step_info_cost() -> tuple[list[dict], float]:
    runs = {}
    for on in (False, True):
        vec = ExcavatorVecEnv(env=ExcavatorEnv(**TASK), num_envs=INFO_ENVS, step_infos=on)
        vec.reset()
        runs[on] = _rate(vec, INFO_STEPS)
        runs[on]()  # warm-up
    ratios, rates = [], {False: [], True: []}
    for _ in range(INTERLEAVED_PAIRS):
        off, on = runs[False](), runs[True]()
        rates[False].append(off)
        rates[True].append(on)
        ratios.append(on / off)
    results = [
        {"path": "sb3_vec_env", "batch": INFO_ENVS, "step_infos": on,
         "env_steps_per_s": statistics.median(rates[on])}
        for on in (False, True)
    ]  # fmt: skip
    for r in results:
        print(f"sb3_vec_env {INFO_ENVS}, step_infos={r['step_infos']}: "
              f"{r['env_steps_per_s']:,.0f} env steps/s")  # fmt: skip
    return results, statistics.median(ratios)


def render_ms() -> float:
    env = ExcavatorEnv(**TASK, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()  # builds the figure
    walls = []
    for _ in range(RENDER_FRAMES):
        env.step(np.zeros(1, np.float32))
        start = time.perf_counter()
        env.render()
        walls.append(time.perf_counter() - start)
    return statistics.median(walls) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/sb3_paths.json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as log_dir:
        results = zoo_paths(log_dir)
    info_results, info_ratio = step_info_cost()
    print(f"step_infos on / off, interleaved: {info_ratio:.3f}")
    frame = render_ms()
    print(f"render: {frame:.1f} ms a frame")
    record = {
        "schema": SCHEMA,
        **TASK,
        "control_dt": DEFAULT_CONTROL_DT,
        "sim_dt": DEFAULT_SIM_DT,
        "cpu": f"{platform.processor() or platform.machine()}, {jax.local_device_count()} "
        f"JAX device(s), {os.cpu_count()} cores",
        "repeats": REPEATS,
        "results": results + info_results,
        "step_infos_on_to_off": {
            "batch": INFO_ENVS,
            "interleaved_pairs": INTERLEAVED_PAIRS,
            "median_ratio": info_ratio,
        },
        "render_ms": {"frames": RENDER_FRAMES, "median": frame},
    }
    with open(args.out, "w") as fh:
        json.dump(record, fh, indent=2)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
