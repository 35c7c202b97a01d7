"""The ``pid_margin_gains`` sweep against ``tuned_pump_margin_pid``: per machine and gain scale,
the least input among the sweep's trials within the tracking budget, beside the shipped tuned
constant's set point, gain scale and input (docs/sweeps.md). The tuned constant is searched on
its own grid, finer in the set point and bounded in the gain scale by the margin loop's
stability limit; the sweep's grid points are not on it, so a sweep point may come a little
below the tuned input, never far.

    python experiments/sweep_tuned_check.py runs/sweep_pid
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from baselines.tuned import TUNED_FILE, load_tuned, within_budget

MARGIN = "controller.params.margin"
GAIN_SCALE = "controller.gain_scale"


def best_within_budget(trials: list[dict], machine: str, gain_scale: float) -> dict | None:
    """The trial of least input on ``machine`` at ``gain_scale`` within the tracking budget."""
    feasible = [
        t for t in trials
        if t["status"] == "ok" and t["axes"]["machine.name"] == machine
        and t["axes"][GAIN_SCALE] == gain_scale
        and within_budget({"rms_share_of_stroke": t["metrics"]["tracking.rms_share_of_stroke"],
                           "max_share_of_stroke": t["metrics"]["tracking.max_share_of_stroke"]})
    ]  # fmt: skip
    return min(feasible, key=lambda t: t["metrics"]["energy_J.input"], default=None)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a directory written by the pid_margin_gains sweep")
    args = parser.parse_args(argv)
    trials = json.loads((Path(args.run_dir) / "results.json").read_text())["trials"]
    shipped = json.loads(TUNED_FILE.read_text())["strategies"]["tuned_pump_margin_pid"]
    print("| machine | gain scale | best margin [MPa] | input [kJ] | RMS / max [% of stroke] |")
    print("|---|---|---|---|---|")
    for machine in dict.fromkeys(t["axes"]["machine.name"] for t in trials):
        for scale in sorted({t["axes"][GAIN_SCALE] for t in trials}):
            best = best_within_budget(trials, machine, scale)
            if best is None:
                print(f"| {machine} | {scale:g} | none within the budget | - | - |")
                continue
            m = best["metrics"]
            print(f"| {machine} | {scale:g} | {best['axes'][MARGIN] / 1e6:.2f} "
                  f"| {m['energy_J.input'] / 1e3:.2f} "
                  f"| {100 * m['tracking.rms_share_of_stroke']:.2f} / "
                  f"{100 * m['tracking.max_share_of_stroke']:.2f} |")  # fmt: skip
        tuned = load_tuned("tuned_pump_margin_pid", machine)
        d = shipped[machine]["digging"]
        print(f"| {machine}, `tuned_pump_margin_pid` | {tuned.values['pump_law.gain_scale']:.3g} "
              f"| {tuned.values['pump_law.margin'] / 1e6:.3f} | {d['input_J'] / 1e3:.2f} "
              f"| {100 * d['rms_share_of_stroke']:.2f} / "
              f"{100 * d['max_share_of_stroke']:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
