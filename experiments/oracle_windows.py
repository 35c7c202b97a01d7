"""Where in the cycle an oracle's saving lies: the tuned constant's schedule with one window of
the oracle's knots spliced in, window by window, each replayed through the env's episode.

    python experiments/oracle_windows.py                       # oracle_pump, casoli_9t, digging
    python experiments/oracle_windows.py --oracle oracle_pump --machine jcb_micro --window 4

For the one-channel oracles (``oracle_pump``, ``oracle_drive_speed``). The tuned constant's
schedule is its displacement trace (or speed) fitted onto the oracle's knots, as the oracle
search starts from it (``experiments/oracles.py``). Each row gives a window's times, the
input of the splice [kJ], its saving against the tuned schedule's replay, and its tracking; the
last row is the oracle's whole schedule. A window that saves within the budget is a place a
closed-loop policy could learn to save; the sum of the windows' savings against the whole
schedule's says how far the savings add up.
"""

from __future__ import annotations

import argparse

import jax
import numpy as np
from jax import numpy as jnp

from baselines import ORACLES, STRATEGIES
from baselines.oracle import PUMP_KNOTS, load_oracle
from baselines.tuned import within_budget
from excavator_env.envs.core import Excavator
from excavator_env.params import MACHINES
from experiments.oracles import CONTROL_DT, SIM_DT, law_knots, scores

# the oracles of one channel, whose knots are all the pump's (the valves' gains are not spliced)
PUMP_ORACLES = tuple(o for o in ORACLES if STRATEGIES[o].action_mode == "pump")


def spliced(tuned: np.ndarray, oracle: np.ndarray, window: int) -> tuple[np.ndarray, list]:
    """Candidates: ``tuned``, then ``tuned`` with each run of ``window`` knots taken from
    ``oracle``, then ``oracle`` whole; and the knot ranges spliced."""
    rows, spans = [tuned], []
    for first in range(0, len(tuned) - window + 1, window):
        x = tuned.copy()
        x[first : first + window] = oracle[first : first + window]
        rows.append(x)
        spans.append((first, first + window - 1))
    return np.stack([*rows, oracle]), spans


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--oracle", default="oracle_pump", choices=PUMP_ORACLES)
    parser.add_argument("--machine", default="casoli_9t", choices=tuple(MACHINES))
    parser.add_argument("--cycle", default="jcmas_digging")
    parser.add_argument("--window", type=int, default=3, help="pump knots per window")
    args = parser.parse_args(argv)
    if not 1 <= args.window <= PUMP_KNOTS:
        parser.error(f"--window: {args.window}; accepted 1 to {PUMP_KNOTS} knots")
    s = STRATEGIES[args.oracle]
    core = Excavator.make(args.machine, s.circuit, args.cycle, s.action_mode, CONTROL_DT, SIM_DT)
    params = core.default_params
    tuned, _ = law_knots(s.against[0], args.machine, args.cycle, s.action_mode)
    oracle = np.asarray(load_oracle(args.oracle, args.machine, args.cycle)["knots"])
    candidates, spans = spliced(tuned, oracle, args.window)
    score = jax.device_get(scores(core, params, jnp.asarray(candidates, jnp.float32)))
    knot_dt = (params.x_ref.shape[0] - 1) * CONTROL_DT / (PUMP_KNOTS - 1)  # [s] between knots
    base = float(score["input_J"][0])
    print(f"{args.oracle}/{args.machine}/{args.cycle}: the tuned {s.against[0]} schedule "
          f"replays at {base / 1e3:.2f} kJ ({_tracking(score, 0)})")  # fmt: skip
    print("| oracle's knots | time s | input kJ | saving kJ | RMS / max % | within budget |")
    print("|---|---|---|---|---|---|")
    labels = [f"{a}-{b} | {a * knot_dt:.1f}-{b * knot_dt:.1f}" for a, b in spans]
    for i, label in enumerate([*labels, f"all | 0-{(PUMP_KNOTS - 1) * knot_dt:.1f}"], start=1):
        ok = within_budget({"rms_share_of_stroke": float(score["rms"][i]),
                            "max_share_of_stroke": float(score["max"][i])})  # fmt: skip
        ok = ok and not bool(score["terminated"][i])
        print(f"| {label} | {score['input_J'][i] / 1e3:.2f} | "
              f"{(base - score['input_J'][i]) / 1e3:.2f} | {_tracking(score, i)} | "
              f"{'yes' if ok else 'no'} |")  # fmt: skip
    windows = base * len(spans) - float(np.sum(score["input_J"][1 : 1 + len(spans)]))
    print(f"sum of the windows' savings {windows / 1e3:.2f} kJ; the whole schedule's "
          f"{(base - score['input_J'][-1]) / 1e3:.2f} kJ")  # fmt: skip


def _tracking(score: dict, i: int) -> str:
    return f"{100 * score['rms'][i]:.2f} / {100 * score['max'][i]:.2f} %"


if __name__ == "__main__":
    main()
