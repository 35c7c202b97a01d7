"""Plant throughput: simulated seconds per wall second at batch 1 and 1,024, and compile time.

    python benchmarks/plant_speed.py --out benchmarks/plant_speed.json
    python benchmarks/plant_speed.py --circuit electro_hydraulic --machine casoli_9t --out F

Random spool commands (and, for the EH pump, random displacement set points) held over each
control interval (0.02 s) at the default sim_dt (2 ms); the whole rollout is one jitted
``lax.scan`` (vmapped for the batch). Medians of repeats after a warm-up call.
"""

import argparse
import json
import platform
import statistics
import time

import jax
import jax.numpy as jnp

from excavator_env.circuits import CIRCUITS, open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.integrate import hold_substeps
from excavator_env.params import MACHINES, get_machine

CONTROL_DT, SIM_DT, N_SUB = 0.02, 0.002, 10
N_INTERVALS = 250  # 5 s simulated per rollout
REPEATS = 5


def make_rollout(machine, circuit: str):
    plant = CIRCUITS[circuit]
    cycle = get_cycle("jcmas_digging", machine, CONTROL_DT)
    theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    state0 = plant.initial_state(machine, theta0)
    speed = jnp.asarray(machine.drive.speed_nominal)

    def rollout(key):
        # columns: three spools in [-1, 1], then the EH displacement set point in [0, 1]
        draws = jax.random.uniform(key, (N_INTERVALS, 4), minval=-1.0, maxval=1.0)

        def interval(state, draw):
            if plant is open_centre:
                command = open_centre.Command(spool=draw[:3], speed=speed)
            else:
                command = plant.Command(
                    spool=draw[:3], speed=speed, displacement=0.5 * (draw[3] + 1.0)
                )
            state, energies = hold_substeps(plant, machine, state, command, SIM_DT, N_SUB)
            return state, energies["input"]

        return jax.lax.scan(interval, state0, draws)[1].sum()

    return rollout


def measure(fn, arg) -> tuple[float, float]:
    start = time.perf_counter()
    jax.block_until_ready(fn(arg))
    compile_s = time.perf_counter() - start
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        jax.block_until_ready(fn(arg))
        times.append(time.perf_counter() - start)
    return compile_s, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/plant_speed.json")
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--machine", default="jcb_micro", choices=tuple(MACHINES))
    parser.add_argument("--circuit", default="open_centre", choices=tuple(CIRCUITS))
    args = parser.parse_args()
    machine = get_machine(args.machine)
    rollout = make_rollout(machine, args.circuit)
    simulated = N_INTERVALS * CONTROL_DT
    results = []
    single = jax.jit(rollout)
    compile_1, wall_1 = measure(single, jax.random.key(0))
    results.append({"batch": 1, "sim_s_per_wall_s": simulated / wall_1, "wall_s": wall_1})
    batched = jax.jit(jax.vmap(rollout))
    keys = jax.random.split(jax.random.key(1), args.batch)
    compile_b, wall_b = measure(batched, keys)
    results.append(
        {
            "batch": args.batch,
            "sim_s_per_wall_s": args.batch * simulated / wall_b,
            "env_steps_per_s": args.batch * N_INTERVALS / wall_b,
            "wall_s": wall_b,
        }
    )
    report = {
        "schema": "excavator-gym/plant-speed/v1",
        "machine": args.machine,
        "circuit": args.circuit,
        "control_dt": CONTROL_DT,
        "sim_dt": SIM_DT,
        "simulated_s_per_rollout": simulated,
        "repeats": REPEATS,
        "cpu": platform.processor() or platform.machine(),
        "devices": [str(d) for d in jax.devices()],
        "compile_s": {"batch_1": compile_1, f"batch_{args.batch}": compile_b},
        "results": results,
    }
    with open(args.out, "w") as fh:
        json.dump(report, fh, indent=2)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
