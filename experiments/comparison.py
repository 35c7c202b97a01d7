"""The learned-strategies comparison (issue 14's targets) from a benchmark's ``results.json``.

    python experiments/comparison.py runs/benchmark/results.json

For each learned strategy, machine and cycle: its input and tracking, each tuned constant on its
channel (input, tracking, the learned row's difference) and whether the target against it holds.
Printed as Markdown (docs/learning.md).
"""

from __future__ import annotations

import argparse
import json

from baselines import LEARNED, STRATEGIES
from baselines.tuned import TUNED_ON

TARGET_SAVING = 0.05  # [-] issue 14: a learned row at least 5 % below its tuned constant
FLOOR_RTOL = 1e-3  # [-] "equal" to a tuned constant on its floor: within 0.1 % of its input


def _row(records: list[dict], machine: str, cycle: str, strategy: str) -> dict | None:
    found = [r for r in records if (r["machine"], r["cycle"], r["strategy"]) ==
             (machine, cycle, strategy)]  # fmt: skip
    return found[0] if found else None


def _tracking(r: dict) -> str:
    t = r["tracking"]
    return f"{100 * t['rms_share_of_stroke']:.2f} / {100 * t['max_share_of_stroke']:.2f}"


def target_met(learned: dict, tuned: dict, cycle: str) -> bool:
    """Issue 14's target of a learned row against one tuned constant: on the training cycle at
    least 5 % lower (or equal, within :data:`FLOOR_RTOL`, where the tuned value sits on its
    range's floor), on the held-out one not above it; the learned row within the budget."""
    if not learned["within_tracking_budget"]:
        return False
    ratio = learned["energy_J"]["input"] / tuned["energy_J"]["input"]
    if cycle != TUNED_ON:
        return ratio <= 1.0 + FLOOR_RTOL
    on_floor = tuned.get("tuned", {}).get("on_floor", False)
    return ratio <= 1.0 - TARGET_SAVING or (on_floor and ratio <= 1.0 + FLOOR_RTOL)


def comparison_rows(records: list[dict]) -> list[list[str]]:
    """One row per learned strategy x machine x cycle x tuned constant it is compared with."""
    rows = []
    machines = sorted({r["machine"] for r in records}, reverse=True)
    cycles = sorted({r["cycle"] for r in records})
    for strategy in LEARNED:
        s = STRATEGIES[strategy]
        for machine in machines:
            for cycle in cycles:
                learned = _row(records, machine, cycle, strategy)
                if learned is None:
                    continue
                for tuned_name in s.against:
                    tuned = _row(records, machine, cycle, tuned_name)
                    e_l, e_t = learned["energy_J"]["input"], tuned["energy_J"]["input"]
                    rows.append([
                        strategy, machine, cycle + (" (held out)" if cycle != TUNED_ON else ""),
                        f"{e_l / 1e3:.2f}", _tracking(learned), tuned_name, f"{e_t / 1e3:.2f}",
                        _tracking(tuned), f"{100 * (e_l / e_t - 1.0):+.1f} %",
                        "yes" if target_met(learned, tuned, cycle) else "no",
                    ])  # fmt: skip
    return rows


HEADER = ["learned", "machine", "cycle", "input kJ", "RMS / max %", "tuned constant", "input kJ",
          "RMS / max %", "learned vs tuned", "target met"]  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="a benchmark's results.json")
    args = parser.parse_args(argv)
    with open(args.results) as fh:
        records = json.load(fh)
    print("| " + " | ".join(HEADER) + " |")
    print("|" + "---|" * len(HEADER))
    for row in comparison_rows(records):
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
