"""The linearised modes of each circuit's continuous model at its standby, in float64.

Settles every circuit of both machines to its standby with the fixed step (as every cycle
starts, :func:`excavator_env.rollout.settle`), then takes the Jacobian of the circuit's ``rhs``
there by backward difference quotients (the plant's switches sit at the values a state rests on,
an empty cavity at zero, and a step back stays on their side) and writes the modes with a
positive real part or above 10 Hz: eigenvalue [1/s], frequency [Hz] and the states that carry
most of each mode. A mode with a positive real part is one the continuous model cannot hold at
standby, and the reference solve has to resolve.

    python experiments/standby_modes.py --out benchmarks/standby_modes.json
"""

import argparse
import json
from pathlib import Path

import jax
import numpy as np
from jax import numpy as jnp
from jax.flatten_util import ravel_pytree

from controllers import pump_margin
from excavator_env.circuits import get_circuit
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.params import MACHINES, get_machine
from excavator_env.rollout import as_float64, settle

CONTROL_DT = 0.02  # [s]
N_SUBSTEPS = 10  # sim_dt = 2 ms, the default
CIRCUITS = ("open_centre", "load_sensing", "electro_hydraulic")
RELATIVE_STEP = 1e-7  # [-] of each state's magnitude: about sqrt(eps) of float64
ABSOLUTE_STEP = 1e-12  # [state units] floor for a state at zero (rates, cavities)
PARTICIPATION_FLOOR = 1e-6  # [state units] magnitude below which a state counts as this size
REPORTED_HZ = 10.0  # [Hz] report every mode above this, and every growing one
GROWTH_FLOOR = 1e-3  # [1/s] growing: faster than this (slower is neutral: bristles, pose)


def standby_state(circuit_name: str, machine_name: str):
    """The fixed step's standby at the digging cycle's first pose, and a centred command."""
    machine = get_machine(machine_name)
    circuit = get_circuit(circuit_name)
    theta0 = jnp.asarray(
        inverse_kinematics(
            machine.linkage, get_cycle("jcmas_digging", machine, CONTROL_DT).waypoints[0]
        )
    )
    speed = jnp.asarray(machine.drive.speed_nominal)
    eh = circuit_name == "electro_hydraulic"
    pump_law = pump_margin if eh else None
    pump_params = pump_margin.default_params(machine, machine_name) if eh else None
    state = settle(circuit, machine, theta0, CONTROL_DT, N_SUBSTEPS, pump_law, pump_params)
    command = circuit.Command(spool=jnp.zeros(3), speed=speed)
    if circuit_name != "open_centre":
        # the EH law holds its standby set point; the LS pump ignores the field
        command = command._replace(displacement=state.alpha_set / machine.ls.pump.alpha_max)
    return circuit, machine, state, command


def modes(circuit_name: str, machine_name: str) -> list[dict]:
    """The standby's modes above ``REPORTED_HZ`` or growing, with their leading states."""
    circuit, machine, state, command = standby_state(circuit_name, machine_name)
    with jax.enable_x64(True):
        params, state, command = as_float64((machine, state, command))
        flat, unravel = ravel_pytree(state)
        names = [
            f"{field}[{i}]" if np.ndim(value) else field
            for field, value in vars(state).items()
            for i in range(max(np.size(value), 1))
        ]
        rates = jax.jit(lambda y: ravel_pytree(circuit.rhs(params, unravel(y), command)[0])[0])
        f0 = np.asarray(rates(flat))
        steps = np.maximum(RELATIVE_STEP * np.abs(np.asarray(flat)), ABSOLUTE_STEP)
        columns = [(f0 - np.asarray(rates(flat.at[i].add(-h)))) / h for i, h in enumerate(steps)]
    jacobian = np.stack(columns, axis=1)
    values, vectors = np.linalg.eig(jacobian)
    out = []
    for k in np.argsort(-values.real):
        value = values[k]
        hz = abs(value.imag) / (2.0 * np.pi)
        if value.imag < 0.0 or (value.real <= GROWTH_FLOOR and hz < REPORTED_HZ):
            continue  # one of each conjugate pair; slow decaying modes left out
        # each state's share of the mode relative to its own magnitude
        weight = np.abs(vectors[:, k]) / np.maximum(np.abs(np.asarray(flat)), PARTICIPATION_FLOOR)
        leading = [names[i] for i in np.argsort(-weight)[:3]]
        out.append({"real_per_s": float(value.real), "hz": float(hz), "leading_states": leading})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    record = {
        f"{machine}/{circuit}": modes(circuit, machine)
        for machine in MACHINES
        for circuit in CIRCUITS
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    for case, found in record.items():
        growing = [m for m in found if m["real_per_s"] > GROWTH_FLOOR]
        print(case, "growing:", [(round(m["real_per_s"], 1), round(m["hz"], 1)) for m in growing])


if __name__ == "__main__":
    main()
