"""The ``benchmark`` runner: every strategy and the ideal bound x machine x cycle x seed.

Runs of one machine and strategy share a compiled program: their cycles (and seeds) are padded
to the longest reference (holding its last pose) and stepped in one ``jax.vmap``; each run's
timeseries is then cut back to its own cycle, which is exact because the rollout is causal. The
results are ``excavator-gym/result/v1`` records (``kind`` says ``baseline``, ``reference`` or
``bound``), written as ``results.json``, ``results.csv``, a text and a Markdown table, and plots.
"""

import hashlib
import json
import os
import platform
from collections import defaultdict
from functools import partial
from importlib.metadata import version
from pathlib import Path

import jax
import numpy as np
import yaml
from jax import numpy as jnp
from tqdm import tqdm

import excavator_env
from baselines import BOUND
from baselines.ideal_bound import ideal_bound
from baselines.tuned import TRACKING_BUDGET, TUNED_ON, load_family
from excavator_env.energy import LEDGER_KEYS, SHARE_KEYS
from excavator_env.envs.core import reward_params, reward_terms
from excavator_env.integrate import n_substeps
from excavator_env.params import get_machine
from excavator_env.rollout import simulate_cycle
from experiments.config import BenchmarkConfig, RunConfig, dump_config
from experiments.plots import (
    plot_energy_tracking,
    plot_loss_breakdown,
    plot_power_panels,
    plot_sankey,
)
from experiments.simulate import (
    RESULT_SCHEMA,
    Run,
    result_record,
    run_from_series,
    tracking_inputs,
    versions,
    write_csv,
)  # fmt: skip

DEFAULT_CONFIG = Path(__file__).parent / "configs" / "benchmark.yaml"
RELATIVE_TO = "classic_load_sensing"  # the table's totals are relative to this strategy
VERSIONED = ("jax", "jaxlib", "equinox", "numpy", "gymnasium", "control")


@partial(jax.jit, static_argnames=("circuit", "control_dt", "n_sub", "pump_law"))
def _batched_series(circuit, machine, op, x_ref, v_ref, theta0, speed, control_dt, n_sub,
                    pump_law, pump_params):  # fmt: skip
    """Timeseries of :func:`simulate_cycle` for a batch of references (leading axis)."""

    def one(xr, vr, th):
        return simulate_cycle(circuit, machine, op, xr, vr, th, speed, control_dt, n_sub,
                              pump_law, pump_params)[2]  # fmt: skip

    return jax.vmap(one)(x_ref, v_ref, theta0)


def _run_group(configs: list[RunConfig]) -> list[Run]:
    """Simulate runs of one machine and strategy in one vmapped program."""
    inputs = [tracking_inputs(c) for c in configs]
    first = inputs[0]
    control_dt = configs[0].integrator.control_dt
    n_sub = n_substeps(control_dt, configs[0].integrator.sim_dt)
    n_max = max(i.cycle.n_steps for i in inputs)

    def padded(array: np.ndarray, mode: str) -> np.ndarray:
        return np.pad(array, ((0, n_max - array.shape[0]), (0, 0)), mode=mode)

    x_ref = jnp.asarray(np.stack([padded(i.cycle.x_ref, "edge") for i in inputs]))
    v_ref = jnp.asarray(np.stack([padded(i.cycle.v_ref, "constant") for i in inputs]))
    theta0 = jnp.stack([i.theta0 for i in inputs])
    series = _batched_series(
        first.circuit, first.machine, first.operator, x_ref, v_ref, theta0, first.speed,
        control_dt, n_sub, first.pump_law, first.pump_params,
    )  # fmt: skip
    host = jax.device_get(series)
    return [
        run_from_series(c, i.cycle, jax.tree.map(lambda leaf, k=k: leaf[k], host))
        for k, (c, i) in enumerate(zip(configs, inputs, strict=True))
    ]


def episode_return(run: Run) -> float:
    """The environment's undiscounted return of the run (its ``reward`` section's weights)."""
    machine = get_machine(run.config.machine.name)
    rw = reward_params(machine, run.config.integrator.control_dt, run.config.reward.model_dump())
    energies = {k: jnp.asarray(run.series[f"energy_{k}"]) for k in LEDGER_KEYS}
    error = (run.series["x"] - run.x_ref) / np.asarray(machine.linkage.cylinder_stroke)
    terms = reward_terms(rw, energies, jnp.asarray(error))
    return float(sum(np.sum(np.asarray(v), dtype=np.float64) for v in terms.values()))


def _sha(config: RunConfig) -> str:
    return hashlib.sha256(dump_config(config).encode()).hexdigest()


def bound_record(config: BenchmarkConfig, machine_name: str, cycle_name: str, seed: int) -> dict:
    """The ``"kind": "bound"`` record of :func:`baselines.ideal_bound.ideal_bound`."""
    from excavator_env.cycles import get_cycle

    machine = get_machine(machine_name)
    cycle = get_cycle(cycle_name, machine, config.integrator.control_dt)
    bound = ideal_bound(machine, cycle)
    # what the bound depends on, hashed as a run's resolved config is
    identity = {"machine": machine_name, "strategy": BOUND, "cycle": cycle_name, "seed": seed,
                "control_dt": config.integrator.control_dt}  # fmt: skip
    return {
        "schema": RESULT_SCHEMA,
        "kind": "bound",
        "machine": machine_name,
        "circuit": None,
        "strategy": BOUND,
        "cycle": cycle_name,
        "seed": seed,
        "duration_s": cycle.duration,
        "control_dt": config.integrator.control_dt,
        "sim_dt": None,
        "energy_J": {"input": bound["input"]},
        "gross_positive_work_J": {k: bound[k] for k in ("boom", "arm", "bucket")},
        "tracking": None,
        "config_sha256": hashlib.sha256(
            yaml.safe_dump(identity, sort_keys=True).encode()
        ).hexdigest(),
        "versions": versions(),
    }


def run_benchmark(config: BenchmarkConfig, progress: bool = True) -> tuple[list[dict], list[Run]]:
    """Records (machine, strategy, cycle, seed order; the bound last per machine) and runs."""
    groups: dict[tuple[str, str], list[RunConfig]] = defaultdict(list)
    for rc in config.runs():
        groups[(rc.machine.name, rc.strategy)].append(rc)
    runs: list[Run] = []
    for configs in tqdm(groups.values(), desc="benchmark", unit="group", disable=not progress):
        runs.extend(_run_group(configs))
    records = []
    for run in runs:
        record = result_record(run, _sha(run.config))
        record["episode_return"] = episode_return(run)
        records.append(record)
    if BOUND in config.strategies:
        for machine in config.machines:
            for cycle in config.cycles:
                records.extend(bound_record(config, machine, cycle, s) for s in config.seeds)
    return records, runs


def _relative(records: list[dict], record: dict) -> float | None:
    """Input relative to :data:`RELATIVE_TO` on the same machine, cycle and seed."""
    for other in records:
        same = all(other[k] == record[k] for k in ("machine", "cycle", "seed"))
        if same and other["strategy"] == RELATIVE_TO:
            return record["energy_J"]["input"] / other["energy_J"]["input"]
    return None


def table_rows(records: list[dict]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the benchmark table: kJ per category (share of input in %), total
    relative to :data:`RELATIVE_TO`, tracking RMS and max (worst actuator, % of stroke), cycle
    time."""
    header = ["machine", "cycle", "strategy", "kind", "input kJ", *SHARE_KEYS,
              f"vs {RELATIVE_TO}", "track RMS %", "track max %", "time s"]  # fmt: skip
    rows = []
    for r in records:
        energy, share = r["energy_J"], r.get("share_of_input")
        cells = [r["machine"], r["cycle"], r["strategy"], r["kind"], f"{energy['input'] / 1e3:.1f}"]
        for key in SHARE_KEYS:
            cells.append(
                "-" if share is None else f"{energy[key] / 1e3:.1f} ({100 * share[key]:.0f}%)"
            )
        rel = _relative(records, r)
        cells.append("-" if rel is None else f"{rel:.3f}")
        tr = r["tracking"]
        cells.append("-" if tr is None else f"{100 * tr['rms_share_of_stroke']:.2f}")
        cells.append("-" if tr is None else f"{100 * tr['max_share_of_stroke']:.2f}")
        cells.append(f"{r['duration_s']:.2f}")
        rows.append(cells)
    return header, rows


def format_text_table(records: list[dict]) -> str:
    """The table as aligned text."""
    header, rows = table_rows(records)
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    return "\n".join(lines)


def format_markdown_table(records: list[dict]) -> str:
    """The table as GitHub Markdown."""
    header, rows = table_rows(records)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def csv_rows(records: list[dict]) -> tuple[list[str], list[list]]:
    """One flat row per record for ``results.csv`` (energies in J, shares as fractions)."""
    names = ["machine", "cycle", "strategy", "kind", "seed", "duration_s", "control_dt", "sim_dt",
             *(f"energy_{k}_J" for k in LEDGER_KEYS), *(f"share_{k}" for k in SHARE_KEYS),
             f"input_vs_{RELATIVE_TO}", "tracking_rms_share_of_stroke",
             "tracking_max_share_of_stroke", "episode_return"]  # fmt: skip
    rows = []
    for r in records:
        tr, share = r["tracking"], r.get("share_of_input") or {}
        rows.append([
            r["machine"], r["cycle"], r["strategy"], r["kind"], r["seed"], r["duration_s"],
            r["control_dt"], r["sim_dt"], *(r["energy_J"].get(k) for k in LEDGER_KEYS),
            *(share.get(k) for k in SHARE_KEYS), _relative(records, r),
            None if tr is None else tr["rms_share_of_stroke"],
            None if tr is None else tr["max_share_of_stroke"], r.get("episode_return"),
        ])  # fmt: skip
    return names, rows


def versions_manifest(config: BenchmarkConfig) -> dict:
    """Package versions, platform and the resolved config's SHA-256."""
    packages = {"excavator_env": excavator_env.__version__}
    packages.update({name: version(name) for name in VERSIONED})
    return {
        "config_sha256": hashlib.sha256(dump_config(config).encode()).hexdigest(),
        "packages": packages,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "machine": platform.machine(),
    }


def _tuned_families(case: list[dict], cycle: str) -> dict[str, list[dict]]:
    """The searched family of each tuned record of ``case``, on the cycle it was tuned on."""
    if cycle != TUNED_ON:
        return {}
    return {r["strategy"]: load_family(r["strategy"], r["machine"]) for r in case if "tuned" in r}


def write_benchmark(
    config: BenchmarkConfig, records: list[dict], runs: list[Run], out_dir: str
) -> None:
    """Write the run directory: config, manifest, results, tables and plots."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "config.resolved.yaml"), "w") as fh:
        fh.write(dump_config(config))
    with open(os.path.join(out_dir, "manifest.json"), "w") as fh:
        json.dump(versions_manifest(config), fh, indent=2)
    with open(os.path.join(out_dir, "results.json"), "w") as fh:
        json.dump(records, fh, indent=2)
    write_csv(os.path.join(out_dir, "results.csv"), *csv_rows(records))
    with open(os.path.join(out_dir, "results.txt"), "w") as fh:
        fh.write(format_text_table(records) + "\n")
    with open(os.path.join(out_dir, "results.md"), "w") as fh:
        fh.write(format_markdown_table(records) + "\n")
    plot_loss_breakdown(records, os.path.join(out_dir, "loss_breakdown.png"))
    by_case: dict[tuple[str, str], list[Run]] = defaultdict(list)
    for run in runs:
        if run.config.seed == config.seeds[0]:
            by_case[(run.config.machine.name, run.config.cycle)].append(run)
    for (machine, cycle), case_runs in by_case.items():
        dt = config.integrator.control_dt
        panels = {
            r.config.strategy: (
                (np.arange(r.cycle.n_steps) + 1) * dt,
                {k: r.series[f"energy_{k}"] / dt for k in LEDGER_KEYS},
            )
            for r in case_runs
        }
        plot_power_panels(panels, os.path.join(out_dir, f"power_{machine}_{cycle}.png"),
                          f"{machine} / {cycle}: power distribution")  # fmt: skip
        case = [r for r in records if (r["machine"], r["cycle"]) == (machine, cycle)
                and r["seed"] == config.seeds[0] and r["kind"] != "bound"]  # fmt: skip
        plot_sankey(case, os.path.join(out_dir, f"sankey_{machine}_{cycle}.png"),
                    f"{machine} / {cycle}: energy flow")  # fmt: skip
        plot_energy_tracking(
            case, _tuned_families(case, cycle), TRACKING_BUDGET.rms_share_of_stroke,
            os.path.join(out_dir, f"energy_tracking_{machine}_{cycle}.png"),
            f"{machine} / {cycle}: input against tracking",
        )  # fmt: skip
