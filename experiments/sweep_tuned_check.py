"""The ``pid_margin_gains`` sweep against ``tuned_pump_margin_pid``: per machine, the least input
among the sweep's trials at gain scale 1 within the tracking budget, beside the shipped tuned
set point (docs/sweeps.md). The tuned constant is searched on a continuous range, the sweep on a
0.05 MPa grid: the sweep's best margin should be the grid point at or above the tuned one.

    python experiments/sweep_tuned_check.py runs/sweep_pid
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from baselines.tuned import load_tuned, within_budget

MARGIN = "controller.params.margin"
GAIN_SCALE = "controller.gain_scale"


def best_within_budget(trials: list[dict], machine: str) -> dict | None:
    """The trial of least input on ``machine`` at gain scale 1 within the tracking budget."""
    feasible = [
        t for t in trials
        if t["status"] == "ok" and t["axes"]["machine.name"] == machine
        and t["axes"][GAIN_SCALE] == 1.0
        and within_budget({"rms_share_of_stroke": t["metrics"]["tracking.rms_share_of_stroke"],
                           "max_share_of_stroke": t["metrics"]["tracking.max_share_of_stroke"]})
    ]  # fmt: skip
    return min(feasible, key=lambda t: t["metrics"]["energy_J.input"], default=None)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a directory written by the pid_margin_gains sweep")
    args = parser.parse_args(argv)
    trials = json.loads((Path(args.run_dir) / "results.json").read_text())["trials"]
    print("| machine | sweep's best margin [MPa] | its input [kJ] | RMS / max [% of stroke] "
          "| tuned_pump_margin_pid [MPa] |")  # fmt: skip
    print("|---|---|---|---|---|")
    for machine in dict.fromkeys(t["axes"]["machine.name"] for t in trials):
        best = best_within_budget(trials, machine)
        tuned = load_tuned("tuned_pump_margin_pid", machine).value
        if best is None:
            print(f"| {machine} | none within the budget | - | - | {tuned / 1e6:.3f} |")
            continue
        m = best["metrics"]
        print(f"| {machine} | {best['axes'][MARGIN] / 1e6:.2f} | {m['energy_J.input'] / 1e3:.2f} "
              f"| {100 * m['tracking.rms_share_of_stroke']:.2f} / "
              f"{100 * m['tracking.max_share_of_stroke']:.2f} | {tuned / 1e6:.3f} |")  # fmt: skip


if __name__ == "__main__":
    main()
