"""What a batch-1 plant step costs on XLA's CPU runtime: kernels per step and the cost of one.

    python benchmarks/kernel_floor.py --out benchmarks/kernel_floor.json

Two measurements, the evidence behind the batch-1 throughput figure (docs/environments.md):

* ``plant_kernels_per_substep``: fused kernels in the compiled loop body of one plant step
  (``jcb_micro`` / ``open_centre``, the functional core's scan at batch 1), and in the env
  step's own body, which runs once per control interval;
* ``empty_kernel_ns``: the time per kernel of a ``lax.scan`` whose body is a chain of tiny
  kernels (each the sum of three sines of the previous sum: a reduction ends a fused kernel),
  the slope of wall time against their number: dispatch with almost no arithmetic.
"""

import argparse
import json
import platform
import re
import statistics
import time

import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.envs.core import Excavator, default_params

CHAIN_LENGTHS = (8, 16, 32, 64)  # kernels per scan iteration
ITERATIONS = 20_000
REPEATS = 5


def _median_wall(fn, arg) -> float:
    jax.block_until_ready(fn(arg))
    walls = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        jax.block_until_ready(fn(arg))
        walls.append(time.perf_counter() - start)
    return statistics.median(walls)


def _chain(length: int):
    weights = jnp.array([0.3, 0.5, 0.7])

    def body(x, _):
        for _ in range(length):
            x = jnp.sum(jnp.sin(x * weights))
        return x, None

    return jax.jit(lambda x: jax.lax.scan(body, x, None, length=ITERATIONS)[0])


def _loop_bodies(hlo: str) -> list[int]:
    """Fused kernels in each while-loop body of an optimised HLO module, largest first."""
    counts = []
    for computation in re.split(r"\n(?=%|ENTRY)", hlo):
        head = computation.split("\n", 1)[0]
        if "region" in head and "fused" not in head:
            counts.append(computation.count(" fusion("))
    return sorted(counts, reverse=True)


def plant_kernels() -> dict[str, int]:
    core = Excavator.make("jcb_micro", "open_centre", "jcmas_digging", "valves", 0.02, 0.002)
    params = default_params(core)

    def episode(key):
        _, state = core.reset(key, params)
        actions = jax.random.uniform(key, (20, core.action_size), minval=-1.0, maxval=1.0)

        def body(state, action):
            _, state, reward, *_ = core.step(key, state, action, params)
            return state, reward

        return jax.lax.scan(body, state, actions)[1].sum()

    hlo = jax.jit(episode).lower(jax.random.PRNGKey(0)).compile().as_text()
    substep, interval = _loop_bodies(hlo)[:2]
    return {"plant_step": substep, "env_step_outside_the_plant_steps": interval}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/kernel_floor.json")
    args = parser.parse_args()
    x = jnp.ones(())
    chains = []
    for length in CHAIN_LENGTHS:
        fn = _chain(length)
        kernels = _loop_bodies(fn.lower(x).compile().as_text())[0]
        ns = _median_wall(fn, x) / ITERATIONS * 1e9
        chains.append({"chain": length, "kernels": kernels, "ns_per_iteration": ns})
        print(f"chain {length}: {kernels} kernels, {ns:.0f} ns an iteration")
    slope = np.polyfit([c["kernels"] for c in chains], [c["ns_per_iteration"] for c in chains], 1)
    kernels = plant_kernels()
    print(f"empty kernel: {slope[0]:.1f} ns; plant kernels per step: {kernels}")
    record = {
        "schema": "excavator-gym/kernel-floor/v1",
        "cpu": f"{platform.processor() or platform.machine()}, {jax.local_device_count()} "
        f"JAX device(s)",
        "iterations": ITERATIONS,
        "repeats": REPEATS,
        "chains": chains,
        "empty_kernel_ns": float(slope[0]),
        "plant_kernels_per_substep": kernels,
    }
    with open(args.out, "w") as fh:
        json.dump(record, fh, indent=2)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
