"""The fixed-step ledger of one tracking run against the adaptive float64 reference (DESIGN.md 3).

Runs a circuit's default strategy on a machine and cycle at the default ``sim_dt`` and
``sim_dt / 2``, and the same closed loop with every control interval solved by
:func:`excavator_env.rollout.reference_cycle` (Kvaerno5 on the circuit's ``rhs`` in float64).
Writes each ledger, each category's difference from the reference as a share of DESIGN.md's
bound (1 % of the category, floored at 1 % of input: a share above 1 fails it) and the wall
times as JSON. ``--intervals N`` keeps the first N control intervals of the cycle; ``--rtol``
sets the reference's relative tolerance per step.

    python experiments/reference_solve.py --circuit load_sensing --machine jcb_micro \
        --out runs/reference/load_sensing_jcb_micro.json
"""

import argparse
import json
import time
from pathlib import Path

import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.energy import agreement_shares
from excavator_env.integrate import REFERENCE_ATOL, REFERENCE_RTOL, n_substeps
from excavator_env.rollout import as_float64, reference_cycle, simulate_cycle
from experiments.config import RunConfig
from experiments.simulate import tracking_inputs


def _ledger(ledger: dict) -> dict[str, float]:
    return {key: float(value) for key, value in ledger.items()}


def run(config: RunConfig, intervals: int | None, rtol: float = REFERENCE_RTOL) -> dict:
    """The fixed-step ledgers at ``sim_dt`` and ``sim_dt / 2`` and the reference's, compared."""
    inp = tracking_inputs(config)
    control_dt = config.integrator.control_dt
    n_sub = n_substeps(control_dt, config.integrator.sim_dt)
    x_ref, v_ref = np.asarray(inp.cycle.x_ref)[:intervals], np.asarray(inp.cycle.v_ref)[:intervals]
    fixed, seconds = {}, {}
    for label, substeps in (("sim_dt", n_sub), ("half_sim_dt", 2 * n_sub)):
        start = time.perf_counter()
        _, ledger, _ = simulate_cycle(
            inp.circuit, inp.machine, inp.operator, jnp.asarray(x_ref), jnp.asarray(v_ref),
            inp.theta0, inp.speed, control_dt, substeps, inp.pump_law, inp.pump_params,
        )  # fmt: skip
        fixed[label] = _ledger(ledger)
        seconds[label] = time.perf_counter() - start
    start = time.perf_counter()
    with jax.enable_x64(True):
        args = as_float64(
            (inp.machine, inp.operator, jnp.asarray(x_ref), jnp.asarray(v_ref), inp.theta0,
             inp.speed)
        )  # fmt: skip
        _, ledger, _ = reference_cycle(
            inp.circuit, *args, control_dt, inp.pump_law, as_float64(inp.pump_params), rtol
        )
        reference = _ledger(ledger)
    seconds["reference"] = time.perf_counter() - start
    return {
        "circuit": config.circuit,
        "strategy": config.strategy,
        "machine": config.machine.name,
        "cycle": config.cycle,
        "intervals": len(x_ref),
        "sim_dt": config.integrator.sim_dt,
        "reference_rtol": rtol,
        "reference_atol": REFERENCE_ATOL,
        "ledger": {**fixed, "reference": reference},
        "share_of_bound": {label: agreement_shares(led, reference) for label, led in fixed.items()},
        "wall_s": seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--circuit", default="open_centre")
    parser.add_argument("--machine", default="jcb_micro")
    parser.add_argument("--cycle", default="jcmas_digging")
    parser.add_argument("--intervals", type=int, default=None, help="first N control intervals")
    parser.add_argument("--rtol", type=float, default=REFERENCE_RTOL, help="per step")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    config = RunConfig(circuit=args.circuit, machine={"name": args.machine}, cycle=args.cycle)
    record = run(config, args.intervals, args.rtol)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    worst = {label: max(shares.values()) for label, shares in record["share_of_bound"].items()}
    print(f"{args.circuit} {args.machine} {args.cycle}: worst share of the bound {worst}")


if __name__ == "__main__":
    main()
