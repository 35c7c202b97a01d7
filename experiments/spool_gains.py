"""How far a pump-valve strategy's spools depart from the operator's command it observes.

    python experiments/spool_gains.py --machine casoli_9t --cycle jcmas_digging \\
        --strategies learned_pump_valves oracle_pump_valves

Per strategy and section, over the steps where the operator moves the section (its command
above :data:`MOVING`): the 10th, 50th and 90th percentiles of the applied spool over the
operator's command, and the share of those steps below and above it. A multiplier below 1 closes
the section under the operator's command and leaves a short pump's flow to the other sections;
above 1 also opens the meter-out edge. This is what sized the pump-valve oracle's family
(``baselines/oracle.py``, :data:`~baselines.oracle.SPOOL_GAIN_RANGE`).
"""

from __future__ import annotations

import argparse

import numpy as np

from baselines import STRATEGIES
from excavator_env.envs.core import JOINTS
from experiments.config import RunConfig
from experiments.simulate import run_simulation

MOVING = 0.05  # [-] of the spool's travel: below this the operator holds the section
SAME = 0.02  # [-] a multiplier within this of 1 counts as the operator's own command
PERCENTILES = (10, 50, 90)
# the strategies that set the spools beside the operator's observed command
SPOOL_STRATEGIES = [name for name, s in STRATEGIES.items() if s.action_mode == "pump_valves"]


def gain_rows(machine: str, cycle: str, strategy: str) -> list[dict]:
    """Per section of ``strategy``'s run: the multiplier's :data:`PERCENTILES` [-] and the
    shares of the moving steps below and above the operator's command [-]."""
    config = RunConfig(machine={"name": machine}, strategy=strategy, cycle=cycle)
    series = run_simulation(config).series
    rows = []
    for i, joint in enumerate(JOINTS):
        operator = series["operator_spool"][:, i]
        moving = np.abs(operator) > MOVING
        gain = series["spool_cmd"][moving, i] / operator[moving]
        rows.append({
            "strategy": strategy, "section": joint, "moving_share": float(moving.mean()),
            "percentiles": np.percentile(gain, PERCENTILES).tolist(),
            "below": float(np.mean(gain < 1.0 - SAME)), "above": float(np.mean(gain > 1.0 + SAME)),
        })  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--machine", default="casoli_9t")
    parser.add_argument("--cycle", default="jcmas_digging")
    parser.add_argument("--strategies", nargs="+", choices=SPOOL_STRATEGIES,
                        default=["learned_pump_valves", "oracle_pump_valves"])  # fmt: skip
    args = parser.parse_args(argv)
    print(f"{args.machine} {args.cycle}: spool over the operator's command where it moves")
    heads = " ".join(f"{f'p{p}':>6s}" for p in PERCENTILES)
    print(f"{'strategy':22s} {'section':8s} {'moving':>6s} {heads} {'below':>6s} {'above':>6s}")
    for strategy in args.strategies:
        for r in gain_rows(args.machine, args.cycle, strategy):
            values = " ".join(f"{v:6.2f}" for v in r["percentiles"])
            print(f"{r['strategy']:22s} {r['section']:8s} {r['moving_share']:6.2f} {values} "
                  f"{r['below']:6.2f} {r['above']:6.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
