"""The learned-strategies comparison (issue 14's targets) from a benchmark's ``results.json``.

    python experiments/comparison.py runs/benchmark/results.json

For each learned strategy, machine and cycle: its input and tracking, each tuned constant on its
channel (input, tracking, the learned row's difference), its oracle, the share of the oracle's
saving over the tuned constant that the policy captures (scored where that saving is at least
:data:`SCORED_SAVING`), and whether each target holds, or lies beyond the oracle (the best the
search found within the budget misses it too); then each oracle's search (the best of each
start, their spread). Printed as Markdown (docs/learning.md).
"""

from __future__ import annotations

import argparse
import json

from baselines import LEARNED, STRATEGIES
from baselines.oracle import ORACLE_FILE
from baselines.tuned import TUNED_ON

TARGET_SAVING = 0.05  # [-] issue 14: a learned row at least 5 % below its tuned constant
SCORED_SAVING = 0.02  # [-] the oracle's saving over the tuned constant that is scored
CAPTURED = 0.70  # [-] share of the oracle's saving a learned row must capture
FLOOR_RTOL = 1e-3  # [-] "equal" to a tuned constant on its floor: within 0.1 % of its input


def _row(records: list[dict], machine: str, cycle: str, strategy: str) -> dict | None:
    found = [r for r in records if (r["machine"], r["cycle"], r["strategy"]) ==
             (machine, cycle, strategy)]  # fmt: skip
    return found[0] if found else None


def _tracking(r: dict) -> str:
    t = r["tracking"]
    return f"{100 * t['rms_share_of_stroke']:.2f} / {100 * t['max_share_of_stroke']:.2f}"


def meets_energy_target(row: dict, tuned: dict, cycle: str) -> bool:
    """Whether ``row``'s input meets issue 14's energy target against one tuned constant: on the
    training cycle at least 5 % lower (or equal, within :data:`FLOOR_RTOL`, where the tuned
    value sits on its range's floor), on the held-out one not above it."""
    ratio = row["energy_J"]["input"] / tuned["energy_J"]["input"]
    if cycle != TUNED_ON:
        return ratio <= 1.0 + FLOOR_RTOL
    on_floor = tuned.get("tuned", {}).get("on_floor", False)
    return ratio <= 1.0 - TARGET_SAVING or (on_floor and ratio <= 1.0 + FLOOR_RTOL)


def target_status(learned: dict, tuned: dict, oracle: dict | None, cycle: str) -> str:
    """Issue 14's target of a learned row against one tuned constant: ``"yes"`` where the row
    is within the budget and meets :func:`meets_energy_target`; where it does not and the
    oracle, within the budget (by construction; checked), misses the energy target too, its input
    (``"beyond the oracle (... kJ)"``: what the search found is an upper bound on the hardware's
    best, so this says the target is out of the search's reach, the issue's deliverable for such
    a row); ``"no"`` otherwise."""
    if learned["within_tracking_budget"] and meets_energy_target(learned, tuned, cycle):
        return "yes"
    reached = oracle and oracle["within_tracking_budget"]
    if reached and not meets_energy_target(oracle, tuned, cycle):
        return f"beyond the oracle ({oracle['energy_J']['input'] / 1e3:.2f} kJ)"
    return "no"


def oracle_capture(learned: dict, tuned: dict, oracle: dict | None, cycle: str) -> tuple[str, str]:
    """The share of the oracle's saving over the tuned constant that the learned row captures,
    and issue 14's target on it: at least :data:`CAPTURED`, scored on the training cycle where
    the oracle saves at least :data:`SCORED_SAVING` (else "not scored"), reported elsewhere."""
    if oracle is None:
        return "-", "-"
    e_l, e_t = learned["energy_J"]["input"], tuned["energy_J"]["input"]
    saving = e_t - oracle["energy_J"]["input"]
    if saving < SCORED_SAVING * e_t:
        side = "below" if saving >= 0.0 else "above"
        return f"oracle {100 * abs(saving) / e_t:.1f} % {side}", "not scored"
    share = (e_t - e_l) / saving
    captured = f"{100 * share:.1f} %"  # one decimal: a share a hair under the target reads as such
    if cycle != TUNED_ON:
        return captured, "reported"
    met = learned["within_tracking_budget"] and share >= CAPTURED
    return captured, "yes" if met else "no"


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
                oracle = _row(records, machine, cycle, s.oracle)
                if learned is None:
                    continue
                for tuned_name in s.against:
                    tuned = _row(records, machine, cycle, tuned_name)
                    e_l, e_t = learned["energy_J"]["input"], tuned["energy_J"]["input"]
                    captured, oracle_met = oracle_capture(learned, tuned, oracle, cycle)
                    rows.append([
                        strategy, machine, cycle + (" (held out)" if cycle != TUNED_ON else ""),
                        f"{e_l / 1e3:.2f}", _tracking(learned), tuned_name, f"{e_t / 1e3:.2f}",
                        _tracking(tuned), f"{100 * (e_l / e_t - 1.0):+.1f} %",
                        "-" if oracle is None else f"{oracle['energy_J']['input'] / 1e3:.2f}",
                        "-" if oracle is None else _tracking(oracle), captured,
                        target_status(learned, tuned, oracle, cycle), oracle_met,
                    ])  # fmt: skip
    return rows


HEADER = ["learned", "machine", "cycle", "input kJ", "RMS / max %", "tuned constant", "input kJ",
          "RMS / max %", "learned vs tuned", "oracle kJ", "RMS / max %",
          "oracle's saving captured", "target vs tuned", "target vs oracle"]  # fmt: skip


ORACLE_HEADER = ["oracle", "machine", "cycle", "input kJ", "RMS / max %", "best per start kJ",
                 "spread kJ", "generations", "evaluations", "search s"]  # fmt: skip


def oracle_rows(oracles: dict) -> list[list[str]]:
    """One row per shipped oracle (``baselines/oracles.json``): what it found, each start's
    best within the budget, their spread and the search's size."""
    rows = []
    for oracle, machines in oracles.items():
        for machine, cycles in machines.items():
            for cycle, e in cycles.items():
                starts = ", ".join(f"{name} " + ("-" if b is None else f"{b['input_J'] / 1e3:.2f}")
                                   for name, b in e["starts"].items())  # fmt: skip
                tracking = (f"{100 * e['rms_share_of_stroke']:.2f} / "
                            f"{100 * e['max_share_of_stroke']:.2f}")  # fmt: skip
                rows.append([oracle, machine, cycle, f"{e['input_J'] / 1e3:.2f}", tracking,
                             starts, f"{e['spread_J'] / 1e3:.2f}", str(e["generations"]),
                             str(e["evaluations"]), f"{e['wall_s']:.0f}"])  # fmt: skip
    return rows


def _markdown(header: list[str], rows: list[list[str]]) -> None:
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="a benchmark's results.json")
    parser.add_argument("--oracles", default=str(ORACLE_FILE), help="the oracles' search file")
    args = parser.parse_args(argv)
    with open(args.results) as fh:
        records = json.load(fh)
    _markdown(HEADER, comparison_rows(records))
    with open(args.oracles) as fh:
        print()
        _markdown(ORACLE_HEADER, oracle_rows(json.load(fh)["oracles"]))


if __name__ == "__main__":
    main()
