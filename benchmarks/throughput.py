"""Environment throughput on this machine, every path a user can take, written as JSON.

    python benchmarks/throughput.py --out benchmarks/throughput.json

At the package's default control_dt and sim_dt (``excavator_env.envs.core``) on ``jcb_micro`` /
``open_centre`` in ``valves`` mode with uniform random actions. Each figure is the median of
REPEATS timed runs after a warm-up run; env steps per second = batch x steps / wall time.

* ``functional``: the core's ``step`` in a jitted ``lax.scan`` (vmapped over the batch);
* ``gym_env``: ``gym.make("excavator_env/Excavator-v0")`` stepped from Python, the median of
  GYM_STEPS single steps (``median_step_us``), resetting where an episode ends;
* ``vector_env`` / ``sb3_vec_env``: the Gymnasium VectorEnv and the SB3 VecEnv at 1,024,
  stepped from Python with numpy actions;
* ``sync_vector_env``: Gymnasium's ``SyncVectorEnv`` over 64 single envs (what a user gets
  without the batched shells);
* ``reference_solver``: one env's control steps through the adaptive float64 reference solve;
* ``cycle_length``: the wall time of one env (the core at batch 1) over CYCLE_MULTIPLES times
  the digging cycle's steps, how cost grows with the work.

``vector_env_to_functional`` is the VectorEnv's share of the core at 1,024 from INTERLEAVED
pairs of runs (a core scan, then as many VectorEnv steps), the median of the pairs' ratios: on
a shared VM whose speed drifts by 10-25 % between runs minutes apart, the paths' separate
medians can give a ratio off by as much. ``functional_4096_to_1024`` is the core's env steps/s
at 4,096 over those at 1,024 from INTERLEAVED pairs the same way.
"""

import argparse
import json
import platform
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.envs.core import DEFAULT_CONTROL_DT, DEFAULT_SIM_DT, Excavator, default_params
from excavator_env.envs.gym_env import ExcavatorEnv, ExcavatorVectorEnv
from excavator_env.envs.sb3 import ExcavatorVecEnv
from excavator_env.integrate import reference_interval
from excavator_env.rollout import as_float64

SCHEMA = "excavator-gym/throughput/v1"
MACHINE, CIRCUIT, MODE = "jcb_micro", "open_centre", "valves"
CONTROL_DT, SIM_DT = DEFAULT_CONTROL_DT, DEFAULT_SIM_DT
REPEATS = 5
FUNCTIONAL = {1: 2000, 64: 200, 1024: 50, 4096: 20, 16384: 5}  # batch -> scanned steps per run
GYM_STEPS = 600  # timed single steps of the gym.make env, after GYM_WARMUP
GYM_WARMUP = 50
CYCLE_MULTIPLES = (1, 4, 16)  # episode lengths timed at batch 1, in digging cycles
SHELL_STEPS = 20  # Python-driven steps per run of the vector shells
SYNC_BATCH, SYNC_STEPS = 64, 10
REFERENCE_STEPS = 5  # control steps through the adaptive solver per run
INTERLEAVED_PAIRS = 10  # core-scan / VectorEnv pairs for the ratio at 1,024


def _median_wall(run: Callable[[], object]) -> tuple[float, float]:
    """(first call incl. compile, median of REPEATS timed calls) [s]."""
    start = time.perf_counter()
    jax.block_until_ready(run())
    first = time.perf_counter() - start
    walls = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        jax.block_until_ready(run())
        walls.append(time.perf_counter() - start)
    return first, statistics.median(walls)


def functional_run(core: Excavator, batch: int, steps: int) -> Callable[[], jax.Array]:
    """A call that rolls ``batch`` envs out for ``steps`` steps: a jitted, vmapped scan."""
    params = default_params(core)

    def episode(key):
        _, state = core.reset(key, params)
        actions = jax.random.uniform(key, (steps, core.action_size), minval=-1.0, maxval=1.0)

        def body(state, action):
            _, state, reward, *_ = core.step(key, state, action, params)
            return state, reward

        return jax.lax.scan(body, state, actions)[1].sum()

    run = jax.jit(jax.vmap(episode))
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    return lambda: run(keys)


def functional(core: Excavator, batch: int, steps: int) -> tuple[float, float]:
    """(compile s, env steps per s) of the core's jitted scan."""
    first, wall = _median_wall(functional_run(core, batch, steps))
    return first - wall, batch * steps / wall


def shell(env, actions: np.ndarray, step: Callable) -> float:
    """Env steps per s of a vector shell driven from Python."""

    def run():
        for a in actions:
            step(env, a)

    _, wall = _median_wall(run)
    return actions.shape[0] * actions.shape[1] / wall


def _interleaved(first: Callable[[], float], second: Callable[[], float]) -> float:
    """Median over INTERLEAVED_PAIRS of ``first() / second()``, each a rate, run in turns."""
    first(), second()  # warm-up
    return statistics.median(first() / second() for _ in range(INTERLEAVED_PAIRS))


def _rate(run: Callable[[], object], steps: int) -> Callable[[], float]:
    """A call that times ``run`` once and gives its env steps per s."""

    def timed() -> float:
        start = time.perf_counter()
        jax.block_until_ready(run())
        return steps / (time.perf_counter() - start)

    return timed


def interleaved_ratio(core: Excavator, env: ExcavatorVectorEnv, actions: np.ndarray) -> float:
    """Median over INTERLEAVED_PAIRS of (VectorEnv steps/s) / (core steps/s) at one batch."""
    steps = actions.shape[0] * actions.shape[1]
    core_rate = _rate(functional_run(core, actions.shape[1], actions.shape[0]), steps)

    def shell_rate() -> float:
        start = time.perf_counter()
        for a in actions:
            env.step(a)
        return steps / (time.perf_counter() - start)

    return _interleaved(shell_rate, core_rate)


def batch_ratio(core: Excavator, large: int, small: int) -> float:
    """Median over INTERLEAVED_PAIRS of the core's env steps/s at ``large`` over ``small``."""
    rates = [
        _rate(functional_run(core, b, FUNCTIONAL[b]), b * FUNCTIONAL[b]) for b in (large, small)
    ]
    return _interleaved(*rates)


def gym_env_step_us() -> float:
    """[us] median of GYM_STEPS steps of the registered single env, from Python."""
    env = gym.make("excavator_env/Excavator-v0", machine=MACHINE, circuit=CIRCUIT,
                   action_mode=MODE)  # fmt: skip
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (GYM_WARMUP + GYM_STEPS, 3))
    walls = []
    for i, action in enumerate(actions.astype(np.float32)):
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        if i >= GYM_WARMUP:
            walls.append(time.perf_counter() - start)
        if terminated or truncated:
            env.reset()
    return statistics.median(walls) * 1e6


def reference_solver(core: Excavator) -> float:
    """Control steps per s of one env through the adaptive float64 reference solve."""
    with jax.enable_x64(True):
        params = as_float64(default_params(core))
        _, state = core.reset(jax.random.PRNGKey(0), params)
        circuit = core.circuit
        command = circuit.Command(spool=jnp.full(3, 0.3), speed=params.machine.drive.speed_nominal)
        solve = jax.jit(lambda s: reference_interval(circuit, params.machine, s, command,
                                                     CONTROL_DT)[0])  # fmt: skip

        def run():
            plant = state.plant
            for _ in range(REFERENCE_STEPS):
                plant = solve(plant)
            return plant

        _, wall = _median_wall(run)
    return REFERENCE_STEPS / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/throughput.json")
    args = parser.parse_args()
    core = Excavator.make(MACHINE, CIRCUIT, "jcmas_digging", MODE, CONTROL_DT, SIM_DT)
    rng = np.random.default_rng(0)
    results, compile_s = [], {}
    for batch, steps in FUNCTIONAL.items():
        compile_s[batch], rate = functional(core, batch, steps)
        results.append({"path": "functional", "batch": batch, "env_steps_per_s": rate})
        print(f"functional batch {batch}: {rate:,.0f} env steps/s")
    for path, make in (
        ("vector_env", lambda: ExcavatorVectorEnv(1024, MACHINE, CIRCUIT, action_mode=MODE)),
        ("sb3_vec_env", lambda: ExcavatorVecEnv(env=ExcavatorEnv(MACHINE, CIRCUIT), num_envs=1024)),
    ):
        env = make()
        env.reset(seed=0) if path == "vector_env" else env.reset()
        actions = rng.uniform(-1, 1, (SHELL_STEPS, 1024, 3)).astype(np.float32)
        rate = shell(env, actions, lambda e, a: e.step(a))
        results.append({"path": path, "batch": 1024, "env_steps_per_s": rate})
        print(f"{path} batch 1024: {rate:,.0f} env steps/s")
        if path == "vector_env":
            ratio = interleaved_ratio(core, env, actions)
            print(f"vector_env / functional at 1024, interleaved: {ratio:.3f}")
    ratio_4096 = batch_ratio(core, 4096, 1024)
    print(f"functional 4096 / 1024, interleaved: {ratio_4096:.3f}")
    step_us = gym_env_step_us()
    results.append({"path": "gym_env", "batch": 1, "env_steps_per_s": 1e6 / step_us,
                    "median_step_us": step_us, "steps": GYM_STEPS})  # fmt: skip
    print(f"gym_env batch 1: {step_us:.0f} us a step (median of {GYM_STEPS})")
    sync = gym.vector.SyncVectorEnv(
        [lambda: ExcavatorEnv(MACHINE, CIRCUIT, action_mode=MODE)] * SYNC_BATCH
    )
    sync.reset(seed=0)
    actions = rng.uniform(-1, 1, (SYNC_STEPS, SYNC_BATCH, 3)).astype(np.float32)
    rate = shell(sync, actions, lambda e, a: e.step(a))
    results.append({"path": "sync_vector_env", "batch": SYNC_BATCH, "env_steps_per_s": rate})
    print(f"sync_vector_env batch {SYNC_BATCH}: {rate:,.0f} env steps/s")
    cycle_length, cycle_steps = [], int(default_params(core).cycle_steps)
    for multiple in CYCLE_MULTIPLES:
        steps = multiple * cycle_steps
        _, wall = _median_wall(functional_run(core, 1, steps))
        cycle_length.append({"cycles": multiple, "steps": steps, "wall_s": wall})
        print(f"batch 1 over {multiple} x the cycle ({steps} steps): {wall:.3f} s")
    rate = reference_solver(core)
    results.append({"path": "reference_solver", "batch": 1, "env_steps_per_s": rate})
    print(f"reference_solver batch 1: {rate:,.2f} env steps/s")
    record = {
        "schema": SCHEMA,
        "machine": MACHINE,
        "circuit": CIRCUIT,
        "action_mode": MODE,
        "control_dt": CONTROL_DT,
        "sim_dt": SIM_DT,
        "cpu": f"{platform.processor() or platform.machine()}, {jax.local_device_count()} "
        f"JAX device(s), {__import__('os').cpu_count()} cores",
        "compile_s": max(compile_s.values()),
        "compile_s_per_batch": compile_s,
        "repeats": REPEATS,
        "results": results,
        "vector_env_to_functional": {
            "batch": 1024,
            "interleaved_pairs": INTERLEAVED_PAIRS,
            "median_ratio": ratio,
        },
        "cycle_length": cycle_length,
        "functional_4096_to_1024": {
            "interleaved_pairs": INTERLEAVED_PAIRS,
            "median_ratio": ratio_4096,
        },
    }
    with open(args.out, "w") as fh:
        json.dump(record, fh, indent=2)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
