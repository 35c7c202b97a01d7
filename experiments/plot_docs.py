"""Regenerate every figure in README.md and docs/ with the project's own commands, after a
plant change.

    python experiments/plot_docs.py --out docs/figures [--skip-training]
        [--benchmark-only | --skip-benchmark]

Each figure comes from the command its doc names:

- ``benchmark_loss_breakdown.png`` (README): ``excavator-gym benchmark`` (its
  ``loss_breakdown.png``); the benchmark's table is printed for README.md;
- ``benchmark_energy_tracking_*.png`` and ``benchmark_learned_commands_*.png``
  (docs/learning.md): the same benchmark's plots; its learned-strategies comparison is printed
  by ``experiments/comparison.py`` for docs/learning.md;
- ``jcmas_<cycle>_strokes.png`` (docs/cycles.md): ``excavator-gym simulate --machine jcb_micro
  --circuit open_centre --cycle <cycle>`` (its ``strokes.png``);
- ``casoli_table3_<circuit>_strokes.png`` and ``_power.png`` (docs/cycles.md): the same on
  ``casoli_9t`` and ``casoli_table3`` (``strokes.png``, ``power_distribution.png``);
- ``bench_*.png`` (docs/load_sensing.md): ``experiments/plot_bench.py``;
- the loss tables of docs/load_sensing.md and docs/cycles.md are printed from
  ``excavator-gym simulate``'s ``result.json`` of each machine and circuit, and docs/machines.md's
  pump-loss table from the same runs' pump pressures (``timeseries.csv``);
- ``sweep_pid_pareto_<machine>.png`` (docs/sweeps.md): ``excavator-gym sweep --config
  experiments/configs/sweeps/pid_margin_gains.yaml`` (its ``pareto_<machine>.png``), and its
  comparison with ``tuned_pump_margin_pid`` from ``experiments/sweep_tuned_check.py``;
- ``jax_ppo_learning_curve.png`` (docs/learning.md): ``excavator-gym train`` on the shipped
  ``jax_ppo`` config, then ``experiments/plot_training.py`` (about 3 minutes on 2 cores; left out
  with ``--skip-training``).

``--benchmark-only`` stops after the benchmark's figures and tables: what changes when only
the strategies do (the plant's own figures stand while its code fingerprint does).
``--skip-benchmark`` makes the rest, the plant's own figures and tables: what a staged plant
change can make before its shipped artefacts are all collected (the benchmark replays them).

Runs go to ``--runs`` (default ``runs/docs``, emptied first); only the figures are copied to
``--out``.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys

import numpy as np

from excavator_env.params import get_machine
from excavator_env.plant.pump import gear_pump
from experiments.cli import main as cli

# docs/learning.md: the benchmark's own energy-tracking and learned-command plots
LEARNING_FIGURES = tuple(f"{kind}_{machine}_{cycle}.png" for kind in ("energy_tracking",
                         "learned_commands") for machine in ("jcb_micro", "casoli_9t")
                         for cycle in ("jcmas_digging", "jcmas_levelling"))  # fmt: skip
SIMULATIONS = {
    # doc figure: (machine, circuit, cycle, the run's file)
    "jcmas_digging_strokes.png": ("jcb_micro", "open_centre", "jcmas_digging", "strokes.png"),
    "jcmas_levelling_strokes.png": ("jcb_micro", "open_centre", "jcmas_levelling", "strokes.png"),
    **{
        f"casoli_table3_{c}_strokes.png": ("casoli_9t", c, "casoli_table3", "strokes.png")
        for c in ("open_centre", "load_sensing", "electro_hydraulic")
    },
    "casoli_table3_load_sensing_power.png": (
        "casoli_9t", "load_sensing", "casoli_table3", "power_distribution.png",
    ),
}  # fmt: skip
TRAIN_CONFIG = "experiments/configs/train/jax_ppo_pump.yaml"
PID_SWEEP = "experiments/configs/sweeps/pid_margin_gains.yaml"
CIRCUITS = ("open_centre", "load_sensing", "electro_hydraulic")
# the docs' loss tables: (doc, cycle, machines), one column per machine and circuit
TABLES = (
    ("docs/load_sensing.md", "jcmas_digging", ("jcb_micro", "casoli_9t")),
    ("docs/load_sensing.md", "jcmas_levelling", ("casoli_9t",)),
    ("docs/cycles.md", "casoli_table3", ("casoli_9t", "jcb_micro")),
)
TABLE_ROWS = ("input", "pump", "pav", "prv", "valves", "compensators", "hoses", "actuators",
              "actuator_work", "residual")  # fmt: skip


def _run(args: list[str]) -> None:
    """A CLI command, failing loudly."""
    if cli(args) != 0:
        raise SystemExit(f"failed: excavator-gym {' '.join(args)}")


def _run_dir(runs: str, machine: str, circuit: str, cycle: str) -> str:
    return os.path.join(runs, f"{machine}_{circuit}_{cycle}")


def _script(path: str, *args: str) -> None:
    subprocess.run([sys.executable, path, *args], check=True)


def _simulated(runs: str, machine: str, circuit: str, cycle: str) -> dict:
    """The ``result.json`` record of ``excavator-gym simulate`` on one case (run once per
    regeneration: ``main`` empties ``runs`` first)."""
    run_dir = _run_dir(runs, machine, circuit, cycle)
    if not os.path.exists(os.path.join(run_dir, "result.json")):
        _run(["simulate", "--machine", machine, "--circuit", circuit, "--cycle", cycle,
              "--out", run_dir])  # fmt: skip
    with open(os.path.join(run_dir, "result.json")) as f:
        return json.load(f)


def loss_table(runs: str, cycle: str, machines: tuple[str, ...]) -> str:
    """A markdown table of every ledger row [kJ] and the worst tracking [% of stroke] of each
    machine and circuit on ``cycle``."""
    cases = [(m, c) for m in machines for c in CIRCUITS]
    records = [_simulated(runs, m, c, cycle) for m, c in cases]
    lines = [f"| `{cycle}`, kJ | " + " | ".join(f"{m} {c}" for m, c in cases) + " |",
             "|---" * (len(cases) + 1) + "|"]  # fmt: skip
    for key in TABLE_ROWS:
        cells = [r["energy_J"].get(key) for r in records]
        if all(v is None or abs(v) < 1e-9 for v in cells):
            continue
        lines.append(f"| {key} | " + " | ".join(
            "-" if v is None else f"{v / 1e3:.3f}" for v in cells) + " |")  # fmt: skip
    if all(r["tracking"] for r in records):
        worst = [r["tracking"] for r in records]
        cells = [f"{100 * t['rms_share_of_stroke']:.2f} / {100 * t['max_share_of_stroke']:.2f}"
                 for t in worst]  # fmt: skip
        lines.append("| worst tracking RMS / max, % of stroke | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _pump_losses(machine, circuit: str, pressures: dict[str, float]) -> dict[str, float]:
    """[W] loss power of ``circuit``'s pump at each gauge pressure [Pa], nominal drive speed (the
    loss model's losses do not depend on the displacement fraction)."""
    pump = machine.pump if circuit == "open_centre" else machine.ls.pump.hydraulics
    speed, fluid = machine.drive.speed_nominal, machine.fluid
    return {k: float(gear_pump(pump, fluid, speed, fluid.p_tank + p).loss_power)
            for k, p in pressures.items()}  # fmt: skip


def pump_loss_table(runs: str, cycle: str = "jcmas_digging") -> str:
    """docs/machines.md: each pump's loss at its circuit's standby (the cycle's first step, which
    starts from standby), at the cycle's mean pump pressure and at its pressure limit."""
    lines = ["| machine, circuit | pump basis | standby | cycle mean | limit |", "|---" * 5 + "|"]
    for name in ("jcb_micro", "casoli_9t"):
        machine = get_machine(name)
        for circuit in ("open_centre", "load_sensing"):
            _simulated(runs, name, circuit, cycle)
            path = os.path.join(_run_dir(runs, name, circuit, cycle), "timeseries.csv")
            p_pump = np.genfromtxt(path, delimiter=",", names=True)["p_pump"] - machine.fluid.p_tank
            limit = (float(np.min(machine.relief.p_crack)) - machine.fluid.p_tank
                     if circuit == "open_centre" else machine.ls.regulator.cutoff)  # fmt: skip
            pressures = {"standby": p_pump[0], "mean": float(np.mean(p_pump)), "limit": limit}
            loss = _pump_losses(machine, circuit, pressures)
            basis = "external gear" if name == "jcb_micro" and circuit == "open_centre" else (
                "axial piston")  # fmt: skip
            cells = [f"{loss[k]:.0f} W at {pressures[k] / 1e6:.1f} MPa" for k in pressures]
            lines.append(f"| {name} {circuit} | {basis} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures")
    parser.add_argument("--runs", default="runs/docs")
    parser.add_argument("--skip-training", action="store_true")
    part = parser.add_mutually_exclusive_group()
    part.add_argument("--benchmark-only", action="store_true")
    part.add_argument("--skip-benchmark", action="store_true")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    shutil.rmtree(args.runs, ignore_errors=True)  # every table from this code, none from a past run

    if not args.skip_benchmark:
        bench_dir = os.path.join(args.runs, "benchmark")
        _run(["benchmark", "--out", bench_dir])
        shutil.copy(os.path.join(bench_dir, "loss_breakdown.png"),
                    os.path.join(args.out, "benchmark_loss_breakdown.png"))  # fmt: skip
        for name in LEARNING_FIGURES:
            shutil.copy(os.path.join(bench_dir, name), os.path.join(args.out, f"benchmark_{name}"))
        _script("experiments/comparison.py", os.path.join(bench_dir, "results.json"))
    if args.benchmark_only:
        print(f"figures written to {args.out}; paste the benchmark's table above into README.md")
        return

    for figure, (machine, circuit, cycle, produced) in SIMULATIONS.items():
        run_dir = _run_dir(args.runs, machine, circuit, cycle)
        _run(["simulate", "--machine", machine, "--circuit", circuit, "--cycle", cycle,
              "--out", run_dir])  # fmt: skip
        shutil.copy(os.path.join(run_dir, produced), os.path.join(args.out, figure))

    _script("experiments/plot_bench.py", "--out", args.out)
    for doc, cycle, machines in TABLES:
        print(f"\n{doc}:\n{loss_table(args.runs, cycle, machines)}")
    print(f"\ndocs/machines.md:\n{pump_loss_table(args.runs)}")

    sweep_dir = os.path.join(args.runs, "sweep_pid")
    _run(["sweep", "--config", PID_SWEEP, "--out", sweep_dir])
    for machine in ("jcb_micro", "casoli_9t"):
        shutil.copy(os.path.join(sweep_dir, f"pareto_{machine}.png"),
                    os.path.join(args.out, f"sweep_pid_pareto_{machine}.png"))  # fmt: skip
    print("\ndocs/sweeps.md:")
    _script("experiments/sweep_tuned_check.py", sweep_dir)

    if not args.skip_training:
        train_dir = os.path.join(args.runs, "jax_ppo_pump")
        shutil.rmtree(train_dir, ignore_errors=True)  # a fresh run, not a resume
        _run(["train", "--config", TRAIN_CONFIG, "--out", train_dir])
        _script("experiments/plot_training.py", train_dir, "--out",
                os.path.join(args.out, "jax_ppo_learning_curve.png"))  # fmt: skip
    tables = "" if args.skip_benchmark else "; paste the benchmark's table above into README.md"
    print(f"figures written to {args.out}{tables}")


if __name__ == "__main__":
    main()
