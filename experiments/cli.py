"""The ``excavator-gym`` command line."""

import argparse
import sys

from pydantic import ValidationError

from experiments.config import load_config

DEFAULT_OUT = "runs/simulate"
DEFAULT_BENCHMARK_OUT = "runs/benchmark"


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
