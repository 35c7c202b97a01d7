"""Where a tracking strategy falls behind its cycle, and what limits it there.

    python experiments/tracking_lag.py --machine jcb_micro --cycle jcmas_levelling \\
        --strategies tuned_pump_margin_pid tuned_load_sensing

For each strategy and actuator: how long the stroke error exceeds :data:`LAG` and, over those
steps, the operator's mean spool command (1 is fully open), the pump's displacement fraction and
the pump-to-LS pressure margin. A lag with the spool fully open and displacement to spare is a
flow limit of the spool at that margin, not of the pump (docs/learning.md, the held-out cycle).
"""

from __future__ import annotations

import argparse

import numpy as np

from baselines.tuned import MPA
from excavator_env.envs.core import JOINTS
from experiments.config import RunConfig
from experiments.simulate import run_simulation

LAG = 0.02  # [m] a stroke error this large counts as falling behind (jcb_micro: ~4 % of stroke)


def _mean_over(values: np.ndarray, steps: np.ndarray) -> float:
    return float(np.mean(values[steps])) if steps.any() else float("nan")


def lag_rows(machine: str, cycle: str, strategy: str) -> list[dict]:
    """Per actuator of ``strategy``'s run: seconds behind by more than :data:`LAG`, and over
    them the mean |spool command| [-], displacement fraction [-] and margin [MPa]."""
    config = RunConfig(machine={"name": machine}, strategy=strategy, cycle=cycle)
    run = run_simulation(config)
    s, dt = run.series, config.integrator.control_dt
    behind = np.abs(s["x"] - run.x_ref) > LAG
    rows = []
    for i, joint in enumerate(JOINTS):
        steps = behind[:, i]
        rows.append({
            "strategy": strategy, "actuator": joint, "behind_s": float(steps.sum() * dt),
            "spool": _mean_over(np.abs(s["spool_cmd"][:, i]), steps),
            "displacement": _mean_over(s["alpha"], steps),
            "margin_MPa": _mean_over((s["p_pump"] - s["p_ls"]) / MPA, steps),
        })  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--machine", default="jcb_micro")
    parser.add_argument("--cycle", default="jcmas_levelling")
    parser.add_argument("--strategies", nargs="+",
                        default=["tuned_pump_margin_pid", "tuned_load_sensing"])  # fmt: skip
    args = parser.parse_args(argv)
    print(f"{args.machine} {args.cycle}: time more than {1e3 * LAG:.0f} mm behind, and over it")
    print(f"{'strategy':24s} {'actuator':8s} {'behind s':>8s} {'|spool|':>8s} {'displ.':>7s} "
          f"{'margin MPa':>10s}")  # fmt: skip
    for strategy in args.strategies:
        for r in lag_rows(args.machine, args.cycle, strategy):
            print(f"{r['strategy']:24s} {r['actuator']:8s} {r['behind_s']:8.2f} {r['spool']:8.3f} "
                  f"{r['displacement']:7.3f} {r['margin_MPa']:10.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
