"""Tune the constants of :mod:`baselines.tuned`: for each tuned strategy on each machine, the value
of its one setting that spends the least input on ``jcmas_digging`` within the tracking budget.

    python experiments/tune_constants.py --out baselines/tuned_constants.json

A grid search, two passes of one vmapped, compiled program each: ``GRID`` points over the
setting's whole range and the baseline's own value, then ``REFINE`` points between the
neighbours of the best point within the budget. Why a grid and not a local optimiser: input
against setting has a cliff where tracking collapses (issue 14 measured one between 1.3 and
1.2 MPa of the PID's set point), and the budget is a constraint, not a smooth cost; a grid sees
the whole family, which the JSON keeps for the energy-tracking plots. Levelling is never tuned
on: the benchmark replays the value.
About 15 minutes on this project's 2-core CPU.
"""

import argparse
import json
from functools import partial

import jax
import numpy as np
from jax import numpy as jnp

from baselines import STRATEGIES
from baselines.tuned import (
    TRACKING_BUDGET,
    TUNED_ON,
    TUNED_SCHEMA,
    Controls,
    TunedSetting,
    within_budget,
)
from excavator_env.fingerprint import code_fingerprint
from excavator_env.integrate import n_substeps
from excavator_env.rollout import simulate_cycle
from experiments.config import IntegratorSection, RunConfig
from experiments.simulate import TrackingInputs, tracking_inputs, tracking_of

GRID = 24  # [-] points over the whole range
REFINE = 16  # [-] points between the best point's neighbours
FLOOR_RTOL = 1e-6  # [-] a value counts as the range's floor: float32 grid against float64 end
TUNED = tuple(name for name, s in STRATEGIES.items() if s.tuned is not None)


@partial(jax.jit, static_argnames=("setting", "circuit", "pump_law", "control_dt", "n_sub"))
def _family(setting, circuit, pump_law, controls, operator, x_ref, v_ref, theta0, values,
            control_dt, n_sub):  # fmt: skip
    """Input [J] (n,) and strokes [m] (n, n_steps, 3) with the setting at each of ``values``."""

    def one(value):
        c = setting.apply(controls, value)
        _, ledger, series = simulate_cycle(
            circuit, c.machine, operator, x_ref, v_ref, theta0, c.speed, control_dt, n_sub,
            pump_law, c.pump_params,
        )  # fmt: skip
        return ledger["input"], series["x"]

    return jax.vmap(one)(values)


def evaluate(setting: TunedSetting, inputs: TrackingInputs, values: np.ndarray, control_dt: float,
             n_sub: int) -> list[dict]:  # fmt: skip
    """One row per value: the setting's value, the input [J] and the worst actuator's tracking."""
    controls = Controls(inputs.machine, inputs.pump_params, inputs.speed)
    energy, x = jax.device_get(_family(
        setting, inputs.circuit, inputs.pump_law, controls, inputs.operator,
        jnp.asarray(inputs.cycle.x_ref), jnp.asarray(inputs.cycle.v_ref), inputs.theta0,
        jnp.asarray(values, jnp.float32), control_dt, n_sub,
    ))  # fmt: skip
    stroke = np.asarray(inputs.machine.linkage.cylinder_stroke)
    rows = []
    for value, e, xi in zip(values, energy, x, strict=True):
        tr = tracking_of(np.asarray(xi), inputs.cycle.x_ref, stroke)
        rows.append({
            "value": float(value), "input_J": float(e),
            "rms_share_of_stroke": tr["rms_share_of_stroke"],
            "max_share_of_stroke": tr["max_share_of_stroke"],
        })  # fmt: skip
    return rows


def best_within_budget(rows: list[dict]) -> dict | None:
    """The row of least input within :data:`TRACKING_BUDGET`, or None if none is."""
    feasible = [r for r in rows if within_budget(r)]
    return min(feasible, key=lambda r: r["input_J"]) if feasible else None


def tune(strategy: str, machine_name: str, control_dt: float, sim_dt: float) -> dict:
    """The tuned entry of one strategy on one machine: value, its digging result and family."""
    setting = STRATEGIES[strategy].tuned
    integrator = {"control_dt": control_dt, "sim_dt": sim_dt}
    base = STRATEGIES[strategy].tunes
    config = RunConfig(machine={"name": machine_name}, strategy=base, cycle=TUNED_ON,
                       integrator=integrator)  # fmt: skip
    inputs = tracking_inputs(config)
    n_sub = n_substeps(control_dt, sim_dt)
    span = setting.range_of(machine_name)
    # the baseline's own value is a candidate too: a tuned constant is never worse than it
    own = setting.read(Controls(inputs.machine, inputs.pump_params, inputs.speed))
    coarse = np.linspace(span.lower, span.upper, GRID)
    rows = evaluate(setting, inputs, np.append(coarse, own), control_dt, n_sub)
    best = best_within_budget(rows)
    if best is None:
        raise RuntimeError(f"{strategy} on {machine_name}: no value in [{span.lower}, "
                           f"{span.upper}] {setting.unit} tracks within "
                           f"{TRACKING_BUDGET}")  # fmt: skip
    i = int(np.argmin(np.abs(coarse - best["value"])))
    fine = np.linspace(coarse[max(i - 1, 0)], coarse[min(i + 1, GRID - 1)], REFINE + 2)[1:-1]
    fine = fine[[not np.any(np.isclose(v, [r["value"] for r in rows])) for v in fine]]
    rows += evaluate(setting, inputs, fine, control_dt, n_sub)
    best = best_within_budget(rows)
    rows.sort(key=lambda r: r["value"])
    return {
        "setting": setting.key,
        "unit": setting.unit,
        "value": best["value"],
        "on_floor": bool(np.isclose(best["value"], span.lower, rtol=FLOOR_RTOL)),
        "range": {"lower": span.lower, "upper": span.upper, "source": span.source},
        "baseline_value": own,
        "digging": {k: best[k] for k in ("input_J", "rms_share_of_stroke", "max_share_of_stroke")},
        "family": rows,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--machines", nargs="+", default=["jcb_micro", "casoli_9t"])
    args = parser.parse_args()
    defaults = IntegratorSection()  # the benchmark's control_dt and sim_dt
    control_dt, sim_dt = defaults.control_dt, defaults.sim_dt
    out = {
        "schema": TUNED_SCHEMA,
        "fingerprint": code_fingerprint(),
        "tuned_on": TUNED_ON,
        "control_dt": control_dt,
        "sim_dt": sim_dt,
        "budget": TRACKING_BUDGET._asdict(),
        "method": f"grid of {GRID} over the range, then {REFINE} between the best point's "
        "neighbours; least input within the budget",
        "strategies": {},
    }
    for strategy in TUNED:
        for machine_name in args.machines:
            entry = tune(strategy, machine_name, control_dt, sim_dt)
            out["strategies"].setdefault(strategy, {})[machine_name] = entry
            d = entry["digging"]
            print(f"{strategy} on {machine_name}: {entry['value']:.6g} {entry['unit']}"
                  f"{' (on the floor)' if entry['on_floor'] else ''}: input "
                  f"{d['input_J'] / 1e3:.2f} kJ, RMS {100 * d['rms_share_of_stroke']:.2f} %, "
                  f"max {100 * d['max_share_of_stroke']:.2f} %", flush=True)  # fmt: skip
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
