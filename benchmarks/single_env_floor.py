"""Where a single env's step goes: the Python shell, the call, and the compiled step itself.

    python benchmarks/single_env_floor.py --out benchmarks/single_env_floor.json

Issue 15 asks for ``gym.make("excavator_env/Excavator-v0")`` at a median of <= 150 us a step.
Each path below times the same configuration (``jcb_micro`` / ``open_centre`` / ``valves``,
the package's default ``control_dt`` and ``sim_dt``), in microseconds per control step:

* ``gym_env``: the registered env stepped from Python, wrappers included;
* ``compiled_call``: the env's compiled step (:func:`excavator_env.envs.gym_env.single_functions`)
  called from Python with its flat state and params buffers, the packed output read back;
* ``compiled_in_scan``: that compiled step in a ``lax.scan``: its compute with no call;
* ``core_params_as_data`` / ``core_params_as_constants``: the core's ``step`` in a scan with
  every output kept, the params passed in or closed over (XLA folds what derives from them);
* ``core_reward_only``: as the last, only the reward kept (what throughput.py's
  ``functional`` path times: XLA drops the observation and the info).

The paths run round-robin, ROUNDS times, and each figure is the median of its rounds: the VM's
speed drifts by 10-25 % over minutes, and interleaving keeps that drift out of the ratios.
"""

import argparse
import json
import os
import platform
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.envs.core import DEFAULT_CONTROL_DT, DEFAULT_SIM_DT, Excavator, default_params
from excavator_env.envs.gym_env import single_functions
from excavator_env.envs.transfer import FlatLayout

SCHEMA = "excavator-gym/single-env-floor/v1"
MACHINE, CIRCUIT, MODE = "jcb_micro", "open_centre", "valves"
CALLS = 300  # Python-driven steps per round of the called paths
SCANNED = 200  # scanned steps per round of the scan paths
ROUNDS = 7
TARGET_US = 150.0  # [us] issue 15's median single-env step


def _called(step: Callable[[np.ndarray], object], actions: np.ndarray) -> Callable[[], float]:
    def run() -> float:
        walls = []
        for action in actions:
            start = time.perf_counter()
            step(action)
            walls.append(time.perf_counter() - start)
        return statistics.median(walls) * 1e6

    return run


def _scanned(run: Callable[[], object], steps: int) -> Callable[[], float]:
    jax.block_until_ready(run())  # compile and warm up

    def timed() -> float:
        start = time.perf_counter()
        jax.block_until_ready(run())
        return (time.perf_counter() - start) / steps * 1e6

    return timed


def paths() -> dict[str, Callable[[], float]]:
    """[us per step] a timing function per path, each compiled and warmed up."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (CALLS, 3)).astype(np.float32)
    env = gym.make("excavator_env/Excavator-v0", machine=MACHINE, circuit=CIRCUIT,
                   action_mode=MODE)  # fmt: skip
    env.reset(seed=0)

    def gym_step(action):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    core = Excavator.make(MACHINE, CIRCUIT, "jcmas_digging", MODE, DEFAULT_CONTROL_DT,
                          DEFAULT_SIM_DT)  # fmt: skip
    params = default_params(core)
    layout = FlatLayout.of(params)
    functions = single_functions(core, layout)
    buffers = jax.device_put(layout.pack(params, np))
    key = jax.random.PRNGKey(0)
    _, flat_state = functions.reset(key, buffers)
    held = {"state": flat_state}

    def call(action):  # past the cycle's end the references hold its last pose: same work
        held["state"], packed = functions.step(held["state"], action, buffers)
        np.asarray(packed)

    _, state = core.reset(key, params)
    scanned = jnp.asarray(rng.uniform(-1, 1, (SCANNED, 3)), jnp.float32)

    def flat_scan(s, b, acts):
        return jax.lax.scan(lambda c, a: functions.step(c, a, b), s, acts)

    def core_scan(p, keep):
        def body(s, a):
            obs, s, reward, terminated, truncated, info = core.step(None, s, a, p)
            return s, keep(obs, reward, terminated, truncated, info)

        return lambda s, acts: jax.lax.scan(body, s, acts)

    flat = jax.jit(flat_scan)
    as_data = jax.jit(lambda s, p, acts: core_scan(p, lambda *out: out)(s, acts))
    as_constants = jax.jit(core_scan(params, lambda *out: out))
    reward_only = jax.jit(core_scan(params, lambda obs, reward, *_: reward))
    for action in actions[:50]:  # compile and warm up the called paths
        gym_step(action)
        call(action)
    return {
        "gym_env": _called(gym_step, actions),
        "compiled_call": _called(call, actions),
        "compiled_in_scan": _scanned(lambda: flat(flat_state, buffers, scanned), SCANNED),
        "core_params_as_data": _scanned(lambda: as_data(state, params, scanned), SCANNED),
        "core_params_as_constants": _scanned(lambda: as_constants(state, scanned), SCANNED),
        "core_reward_only": _scanned(lambda: reward_only(state, scanned), SCANNED),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/single_env_floor.json")
    args = parser.parse_args()
    timed = paths()
    rounds = {name: [] for name in timed}
    for _ in range(ROUNDS):
        for name, run in timed.items():
            rounds[name].append(run())
    medians = {name: statistics.median(values) for name, values in rounds.items()}
    for name, us in medians.items():
        print(f"{name:26s} {us:8.1f} us a step")
    record = {
        "schema": SCHEMA,
        "machine": MACHINE,
        "circuit": CIRCUIT,
        "action_mode": MODE,
        "control_dt": DEFAULT_CONTROL_DT,
        "sim_dt": DEFAULT_SIM_DT,
        "cpu": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "rounds": ROUNDS,
        "calls_per_round": CALLS,
        "scanned_steps_per_round": SCANNED,
        "target_us": TARGET_US,
        "median_us_per_step": medians,
        "rounds_us_per_step": rounds,
    }
    with open(args.out, "w") as fh:
        json.dump(record, fh, indent=2)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
