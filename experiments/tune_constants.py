"""Tune the constants of :mod:`baselines.tuned`: for each tuned strategy on each machine, the values
of its settings that spend the least input on ``jcmas_digging`` within the tracking budget.

    python experiments/tune_constants.py --out baselines/tuned_constants.json

A grid search, two passes of one vmapped, compiled program each: ``GRID`` points over the first
setting's whole range (``SECOND_GRID`` log-spaced points over a second setting's, as a product)
and the baseline's own values, then ``REFINE`` points of the first setting between the
neighbours of the best point within the budget, the second at its best. Why a grid and not a
local optimiser: input against setting has a cliff where tracking collapses (issue 14 measured
one between 1.3 and 1.2 MPa of the PID's set point), and the budget is a constraint, not a
smooth cost; a grid sees the whole family, which the JSON keeps for the energy-tracking plots.
Levelling is never tuned on: the benchmark replays the values.
About 10 minutes on this project's 2-core CPU (9 in session 22).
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

GRID = 24  # [-] points over the first setting's whole range
SECOND_GRID = 8  # [-] log-spaced points over a second setting's range (a factor on gains)
REFINE = 16  # [-] points between the best point's neighbours
FLOOR_RTOL = 1e-6  # [-] a value counts as the range's floor: float32 grid against float64 end
TUNED = tuple(name for name, s in STRATEGIES.items() if s.tuned)


@partial(jax.jit, static_argnames=("settings", "circuit", "pump_law", "control_dt", "n_sub"))
def _family(settings, circuit, pump_law, controls, operator, x_ref, v_ref, theta0, values,
            control_dt, n_sub):  # fmt: skip
    """Input [J] (n,) and strokes [m] (n, n_steps, 3) with the settings at each row of
    ``values`` (n, len(settings))."""

    def one(row):
        c = controls
        for setting, value in zip(settings, row, strict=True):
            c = setting.apply(c, value)
        _, ledger, series = simulate_cycle(
            circuit, c.machine, operator, x_ref, v_ref, theta0, c.speed, control_dt, n_sub,
            pump_law, c.pump_params,
        )  # fmt: skip
        return ledger["input"], series["x"]

    return jax.vmap(one)(values)


def evaluate(settings: tuple[TunedSetting, ...], inputs: TrackingInputs, values: np.ndarray,
             control_dt: float, n_sub: int) -> list[dict]:  # fmt: skip
    """One row per row of ``values`` (n, len(settings)): the first setting's ``value``, every
    setting's ``values`` by key, the input [J] and the worst actuator's tracking."""
    controls = Controls(inputs.machine, inputs.pump_params, inputs.speed)
    energy, x = jax.device_get(_family(
        settings, inputs.circuit, inputs.pump_law, controls, inputs.operator,
        jnp.asarray(inputs.cycle.x_ref), jnp.asarray(inputs.cycle.v_ref), inputs.theta0,
        jnp.asarray(values, jnp.float32), control_dt, n_sub,
    ))  # fmt: skip
    stroke = np.asarray(inputs.machine.linkage.cylinder_stroke)
    rows = []
    for row, e, xi in zip(values, energy, x, strict=True):
        tr = tracking_of(np.asarray(xi), inputs.cycle.x_ref, stroke)
        rows.append({
            "value": float(row[0]),
            "values": {s.key: float(v) for s, v in zip(settings, row, strict=True)},
            "input_J": float(e),
            "rms_share_of_stroke": tr["rms_share_of_stroke"],
            "max_share_of_stroke": tr["max_share_of_stroke"],
        })  # fmt: skip
    return rows


def best_within_budget(rows: list[dict]) -> dict | None:
    """The row of least input within :data:`TRACKING_BUDGET`, or None if none is."""
    feasible = [r for r in rows if within_budget(r)]
    return min(feasible, key=lambda r: r["input_J"]) if feasible else None


def _grid(setting: TunedSetting, machine_name: str, points: int, log: bool) -> np.ndarray:
    span = setting.range_of(machine_name)
    if log:
        return np.geomspace(span.lower, span.upper, points)
    return np.linspace(span.lower, span.upper, points)


def _setting_entry(setting: TunedSetting, machine_name: str, value: float) -> dict:
    span = setting.range_of(machine_name)
    on_bound = next((end for end, bound in (("lower", span.lower), ("upper", span.upper))
                     if np.isclose(value, bound, rtol=FLOOR_RTOL)), None)  # fmt: skip
    return {
        "key": setting.key,
        "unit": setting.unit,
        "value": value,
        "on_bound": on_bound,
        "range": {"lower": span.lower, "upper": span.upper, "source": span.source},
    }


def tune(strategy: str, machine_name: str, control_dt: float, sim_dt: float) -> dict:
    """The tuned entry of one strategy on one machine: its settings' values, its digging result
    and the family searched."""
    settings = STRATEGIES[strategy].tuned
    first = settings[0]
    integrator = {"control_dt": control_dt, "sim_dt": sim_dt}
    base = STRATEGIES[strategy].tunes
    config = RunConfig(machine={"name": machine_name}, strategy=base, cycle=TUNED_ON,
                       integrator=integrator)  # fmt: skip
    inputs = tracking_inputs(config)
    n_sub = n_substeps(control_dt, sim_dt)
    # the baseline's own values are a candidate too: a tuned constant is never worse than them
    own = [s.read(Controls(inputs.machine, inputs.pump_params, inputs.speed)) for s in settings]
    axes = [_grid(first, machine_name, GRID, log=False)]
    axes += [_grid(s, machine_name, SECOND_GRID, log=True) for s in settings[1:]]
    coarse = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(settings))
    rows = evaluate(settings, inputs, np.vstack([coarse, own]), control_dt, n_sub)
    best = best_within_budget(rows)
    if best is None:
        raise RuntimeError(f"{strategy} on {machine_name}: no values of "
                           f"{[s.key for s in settings]} in their ranges track within "
                           f"{TRACKING_BUDGET}")  # fmt: skip
    i = int(np.argmin(np.abs(axes[0] - best["value"])))
    fine = np.linspace(axes[0][max(i - 1, 0)], axes[0][min(i + 1, GRID - 1)], REFINE + 2)[1:-1]
    others = [best["values"][s.key] for s in settings[1:]]
    tried = [r["value"] for r in rows if [r["values"][s.key] for s in settings[1:]] == others]
    fine = [[v, *others] for v in fine if not np.any(np.isclose(v, tried))]
    rows += evaluate(settings, inputs, np.asarray(fine), control_dt, n_sub)
    best = best_within_budget(rows)
    rows.sort(key=lambda r: [r["values"][s.key] for s in reversed(settings)])
    entries = [_setting_entry(s, machine_name, best["values"][s.key]) for s in settings]
    return {
        "setting": first.key,
        "unit": first.unit,
        "value": best["value"],
        "on_floor": entries[0]["on_bound"] == "lower",
        "range": entries[0]["range"],
        "baseline_value": own[0],
        "settings": [{**e, "baseline_value": o} for e, o in zip(entries, own, strict=True)],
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
        "method": f"grid of {GRID} over the first setting's range (times {SECOND_GRID} "
        f"log-spaced over a second's), then {REFINE} of the first between the best point's "
        "neighbours; least input within the budget",
        "strategies": {},
    }
    for strategy in TUNED:
        for machine_name in args.machines:
            entry = tune(strategy, machine_name, control_dt, sim_dt)
            out["strategies"].setdefault(strategy, {})[machine_name] = entry
            d = entry["digging"]
            values = ", ".join(
                f"{e['key']} {e['value']:.6g} {e['unit']}"
                + (f" (on its {e['on_bound']} end)" if e["on_bound"] else "")
                for e in entry["settings"]
            )
            print(f"{strategy} on {machine_name}: {values}: input "
                  f"{d['input_J'] / 1e3:.2f} kJ, RMS {100 * d['rms_share_of_stroke']:.2f} %, "
                  f"max {100 * d['max_share_of_stroke']:.2f} %", flush=True)  # fmt: skip
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
