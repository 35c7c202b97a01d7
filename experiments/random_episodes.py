"""Random spool (and displacement) inputs over the whole range: 1,000 episodes per machine and
circuit, both machines in one batched, compiled run per circuit, with each episode's ledger
residual, lowest chamber pressure and highest gallery pressure. ``tests/test_robustness.py``
holds them to their bounds.

    python experiments/random_episodes.py --out runs/random_episodes.json [--sim-dt 0.002 0.001]

The JSON gives per machine, circuit and ``sim_dt`` the worst and 99th-percentile residual as a
share of input and how many episodes miss 0.1 % (issue 13's target): the residual's order in
``sim_dt`` is the scheme's, docs/model.md.
"""

import argparse
import json

import jax
import jax.numpy as jnp
import numpy as np

from excavator_env.circuits import CIRCUITS
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.integrate import hold_substeps
from excavator_env.params import MACHINES, get_machine
from experiments.batch import stack

N_EPISODES = 1000
N_INTERVALS = 100  # 2 s at control_dt = 0.02 s
HOLD = 10  # control intervals a random command is held (0.2 s)
CONTROL_DT = 0.02  # [s]
SIM_DT = 0.002  # [s] the default
TARGET = 1e-3  # [-] issue 13's closure target for every random episode


def random_episodes(
    circuit_name: str, sim_dt: float = SIM_DT, machine_names: tuple[str, ...] = tuple(MACHINES)
) -> dict[str, dict]:
    """Per machine, per episode (arrays of ``N_EPISODES``): all states finite, the lowest chamber
    and highest gallery pressure [Pa], input and residual [J]; the machine's lowest relief
    setting and vapour pressure [Pa]. Spools uniform in [-1, 1] and (EH) the displacement in
    [0, 1], each held ``HOLD`` intervals, from the digging cycle's start pose at the nominal
    drive speed. Every machine runs the same keys, all in one compiled program
    (:func:`experiments.batch.stack`)."""
    circuit = CIRCUITS[circuit_name]
    machines = [get_machine(name) for name in machine_names]
    states0 = []
    for machine in machines:
        cycle = get_cycle("jcmas_digging", machine, CONTROL_DT)
        theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
        states0.append(circuit.initial_state(machine, theta0))
    n_sub = round(CONTROL_DT / sim_dt)

    def episode(machine, state0, key):
        # spools in [-1, 1] and, as a fourth entry, a displacement command in [0, 1]
        commands = jax.random.uniform(key, (N_INTERVALS // HOLD, 4), minval=-1.0, maxval=1.0)
        commands = jnp.repeat(commands, HOLD, axis=0)
        speed = machine.drive.speed_nominal

        def interval(carry, command_row):
            state, totals = carry
            command = circuit.Command(spool=command_row[:3], speed=speed)
            if circuit_name == "electro_hydraulic":
                command = command._replace(displacement=0.5 * (command_row[3] + 1.0))
            state, energies = hold_substeps(circuit, machine, state, command, sim_dt, n_sub)
            totals = {k: totals[k] + energies[k] for k in totals}
            low = jnp.minimum(jnp.min(state.p_a), jnp.min(state.p_b))
            return (state, totals), (low, state.p_sys)

        totals0 = {"input": 0.0, "residual": 0.0}
        (state, totals), (low, p_sys) = jax.lax.scan(interval, (state0, totals0), commands)
        finite = jnp.all(
            jnp.array([jnp.all(jnp.isfinite(leaf)) for leaf in jax.tree.leaves(state)])
        )
        return finite, jnp.min(low), jnp.max(p_sys), totals["input"], totals["residual"]

    keys = jax.random.split(jax.random.key(0), N_EPISODES)
    per_machine = jax.vmap(jax.vmap(episode, in_axes=(None, None, 0)), in_axes=(0, 0, None))
    outputs = jax.device_get(jax.jit(per_machine)(stack(machines), stack(states0), keys))
    runs = {}
    for k, (name, machine) in enumerate(zip(machine_names, machines, strict=True)):
        relief = machine.relief if circuit_name == "open_centre" else machine.ls.relief
        finite, low, high, energy_in, residual = (np.asarray(x[k]) for x in outputs)
        runs[name] = {
            "finite": finite,
            "low": low,
            "high": high,
            "energy_in": energy_in,
            "residual": residual,
            "relief": float(np.min(np.asarray(relief.p_crack))),  # the lowest setting limits
            "p_vapour": machine.fluid.p_vapour,
        }
    return runs


def summary(episodes: dict) -> dict:
    """Worst and 99th-percentile |residual| / input and the episodes above :data:`TARGET`."""
    share = np.abs(episodes["residual"]) / episodes["energy_in"]
    return {
        "max_residual_share": float(share.max()),
        "p99_residual_share": float(np.percentile(share, 99)),
        "episodes_above_target": int(np.sum(share > TARGET)),
        "lowest_pressure_Pa": float(episodes["low"].min()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--sim-dt", type=float, nargs="+", default=[SIM_DT])
    args = parser.parse_args()
    rows = []
    for sim_dt in args.sim_dt:
        for circuit_name in sorted(CIRCUITS):
            for machine_name, episodes in random_episodes(circuit_name, sim_dt).items():
                row = {"machine": machine_name, "circuit": circuit_name, "sim_dt": sim_dt,
                       **summary(episodes)}  # fmt: skip
                rows.append(row)
                print(f"{machine_name} {circuit_name} sim_dt {sim_dt}: residual max "
                      f"{100 * row['max_residual_share']:.3f} %, p99 "
                      f"{100 * row['p99_residual_share']:.3f} %, "
                      f"{row['episodes_above_target']} above 0.1 %", flush=True)  # fmt: skip
    with open(args.out, "w") as fh:
        json.dump({"n_episodes": N_EPISODES, "target": TARGET, "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
