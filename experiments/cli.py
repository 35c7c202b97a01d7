"""The ``excavator-gym`` command line."""

import argparse
import os
import sys

from pydantic import ValidationError

from experiments.config import load_config

DEFAULT_OUT = "runs/simulate"
DEFAULT_BENCHMARK_OUT = "runs/benchmark"
DEFAULT_TRAIN_OUT = "runs/train"
DEFAULT_EVALUATE_OUT = "runs/evaluate"
DEFAULT_SWEEP_OUT = "runs/sweep"


def _benchmark(args: argparse.Namespace) -> int:
    import time

    from experiments.benchmark import (
        DEFAULT_CONFIG,
        format_text_table,
        run_benchmark,
        write_benchmark,
    )  # fmt: skip
    from experiments.config import BenchmarkConfig

    config = load_config(args.config or str(DEFAULT_CONFIG), list(args.set or []), BenchmarkConfig)
    start = time.perf_counter()
    records, runs = run_benchmark(config)
    write_benchmark(config, records, runs, args.out)
    print(format_text_table(records))
    print(f"{len(records)} records in {time.perf_counter() - start:.0f} s, results in {args.out}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from experiments.report import write_report

    print(write_report(args.run_dir))
    return 0


def _simulate(args: argparse.Namespace) -> int:
    overrides = list(args.set or [])
    # convenience flags are shorthands for --set and win over it
    for flag, key in (
        ("machine", "machine.name"),
        ("circuit", "circuit"),
        ("strategy", "strategy"),
        ("cycle", "cycle"),
        ("sim_dt", "integrator.sim_dt"),
        ("control_dt", "integrator.control_dt"),
    ):
        value = getattr(args, flag)
        if value is not None:
            overrides.append(f"{key}={value}")
    config = load_config(args.config, overrides)
    from experiments.simulate import format_table, run_simulation, write_run

    record = write_run(run_simulation(config), args.out)
    print(f"{config.machine.name} / {config.strategy} / {config.cycle}: "
          f"{record['duration_s']:.1f} s, results in {args.out}")  # fmt: skip
    print(format_table(record))
    return 0


def _train(args: argparse.Namespace) -> int:
    from experiments.train_config import TrainConfig

    overrides = list(args.set or [])
    if args.resume:
        from experiments.train import load_run_config

        base = load_run_config(args.resume).model_dump(mode="json")
        config = load_config(None, overrides, TrainConfig, base=base)
        out = args.resume
    else:
        if not args.config:
            raise ValueError("--config: give a training config (experiments/configs/train/)")
        config = load_config(args.config, overrides, TrainConfig)
        out = args.out
    from experiments.train import train

    record = train(config, out, resume=bool(args.resume))
    tr = record["tracking"]
    print(f"{config.algorithm.name} on {config.env.machine} / {config.env.circuit} / "
          f"{config.env.action_mode}: input {record['energy_J']['input']:.0f} J, return "
          f"{record['episode_return']:.1f}, tracking RMS {100 * tr['rms_share_of_stroke']:.2f} % "
          f"of stroke; results in {out}")  # fmt: skip
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from experiments.evaluate import evaluate
    from experiments.simulate import format_table

    record = evaluate(args.checkpoint, args.out, args.machine, args.cycle)
    print(f"{record['machine']} / {record['strategy']} / {record['cycle']}: return "
          f"{record['episode_return']:.1f}, results in {args.out}")  # fmt: skip
    print(format_table(record))
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from experiments.sweeps import run_sweep

    document = run_sweep(args.config, list(args.set or []), args.out, args.backend, args.address,
                         args.workers)  # fmt: skip
    status = [t["status"] for t in document["trials"]]
    print(f"{len(status)} trials ({status.count('ok')} ok, {status.count('error')} failed, "
          f"{status.count('stopped')} stopped); results in {args.out}")  # fmt: skip
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with its subcommands."""
    parser = argparse.ArgumentParser(prog="excavator-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="simulate one cycle and write its loss breakdown")
    sim.add_argument("--config", help="YAML run config")
    sim.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key")
    sim.add_argument("--out", default=DEFAULT_OUT, help="run directory")
    sim.add_argument("--machine")
    sim.add_argument("--circuit")
    sim.add_argument("--strategy")
    sim.add_argument("--cycle")
    sim.add_argument("--sim-dt", dest="sim_dt", type=float)
    sim.add_argument("--control-dt", dest="control_dt", type=float)
    sim.set_defaults(func=_simulate)
    bench = sub.add_parser(
        "benchmark", help="every baseline, reference and the bound on every machine and cycle"
    )
    bench.add_argument("--config", help="YAML benchmark config (default: the shipped one)")
    bench.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    bench.add_argument("--out", default=DEFAULT_BENCHMARK_OUT, help="run directory")
    bench.set_defaults(func=_benchmark)
    train = sub.add_parser("train", help="train a pump/valve policy from a config")
    train.add_argument("--config", help="YAML training config (experiments/configs/train/)")
    train.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    train.add_argument("--out", default=DEFAULT_TRAIN_OUT, help="run directory")
    train.add_argument("--resume", metavar="DIR", help="continue the run in DIR")
    train.set_defaults(func=_train)
    evaluate = sub.add_parser("evaluate", help="run a policy checkpoint over a tracking cycle")
    evaluate.add_argument("checkpoint", help="a checkpoint directory (policy.safetensors + json)")
    evaluate.add_argument("--machine", help="default: the checkpoint's")
    evaluate.add_argument("--cycle", help="default: the checkpoint's")
    evaluate.add_argument("--out", default=DEFAULT_EVALUATE_OUT, help="run directory")
    evaluate.set_defaults(func=_evaluate)
    sweep = sub.add_parser("sweep", help="trials over config keys and seeds, locally or on Ray")
    sweep.add_argument("--config", required=True, help="YAML sweep config (experiments/configs/"
                       "sweeps/)")  # fmt: skip
    sweep.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    sweep.add_argument("--out", default=DEFAULT_SWEEP_OUT, help="run directory; an existing one "
                       "of the same sweep is resumed")  # fmt: skip
    sweep.add_argument("--backend", default="local", help="local (vmapped groups, a process "
                       "pool) or ray (Ray Tune trials)")  # fmt: skip
    sweep.add_argument("--address", help="a running Ray cluster's address (default: start a "
                       "local Ray instance)")  # fmt: skip
    sweep.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                       help="local backend: processes running groups side by side")  # fmt: skip
    sweep.set_defaults(func=_sweep)
    report = sub.add_parser("report", help="a static HTML page of a benchmark run directory")
    report.add_argument("run_dir", help="a directory written by `excavator-gym benchmark`")
    report.set_defaults(func=_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; configuration errors print one clear line and exit with status 2."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValidationError, ValueError) as err:
        print(f"excavator-gym: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
