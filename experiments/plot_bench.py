"""Run both seed 001 rig cycles on the LS pump and plot pressures, flows and displacement.

    python experiments/plot_bench.py --out docs/figures

Writes ``bench_double_compensation.png`` and ``bench_flow_saturation.png`` and prints the figures
docs/load_sensing.md quotes (margins, flow changes, flow-sharing ratio).
"""

import argparse
import os

import numpy as np

from excavator_env.circuits import load_sensing
from excavator_env.cycles.bench import BENCH_CYCLES, get_bench_cycle
from excavator_env.params.sets import bench_two_sections
from excavator_env.rollout import simulate_bench_cycle
from experiments.plots import plot_rig

CONTROL_DT, N_SUB = 0.02, 10  # [s], substeps: the default 2 ms physics step


def run(name: str) -> tuple[object, dict[str, np.ndarray]]:
    """The rig cycle ``name`` on the LS pump; returns the cycle and its timeseries."""
    cycle = get_bench_cycle(name, CONTROL_DT)
    _, _, series = simulate_bench_cycle(load_sensing, bench_two_sections.parameters(), cycle, N_SUB)
    return cycle, {k: np.asarray(v) for k, v in series.items() if k != "state"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for name in sorted(BENCH_CYCLES):
        cycle, series = run(name)
        t = (np.arange(cycle.n_steps) + 1) * CONTROL_DT
        title = f"bench_two_sections / load_sensing / {name}"
        plot_rig(t, series, os.path.join(args.out, f"{name}.png"), title)
        margin = series["p_pump"] - series["p_ls"]
        steps = {"bench_double_compensation": (4.0, 19.0), "bench_flow_saturation": (20.0, 50.0)}
        i, j = (round(s / CONTROL_DT) for s in steps[name])
        print(
            f"{name}: margin {margin[i] / 1e6:.3f} MPa at {steps[name][0]} s, "
            f"{margin[j] / 1e6:.3f} MPa at {steps[name][1]} s; section flows [l/min] "
            f"{np.round(series['q_sections'][i] * 6e4, 2)} -> "
            f"{np.round(series['q_sections'][j] * 6e4, 2)}"
        )


if __name__ == "__main__":
    main()
