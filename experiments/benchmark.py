"""The ``benchmark`` runner: every strategy and the ideal bound x machine x cycle x seed.

Runs of one machine and strategy share a compiled program: their cycles (and seeds) are padded
to the longest reference (holding its last pose) and stepped in one ``jax.vmap``; each run's
timeseries is then cut back to its own cycle, which is exact because the rollout is causal. The
results are ``excavator-gym/result/v1`` records (``kind`` says ``baseline``, ``reference`` or
``bound``), written as ``results.json``, ``results.csv``, a text and a Markdown table, and plots.
"""

import hashlib
import json
import multiprocessing
import os
import platform
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from importlib.metadata import version
from pathlib import Path

import jax
import numpy as np
import yaml
from jax import numpy as jnp
from tqdm import tqdm

import excavator_env
from baselines import BOUND, STRATEGIES
from baselines.ideal_bound import ideal_bound
from baselines.tuned import TRACKING_BUDGET, TUNED_ON, load_family
from excavator_env.energy import LEDGER_KEYS, SHARE_KEYS
from excavator_env.envs.core import reward_params, reward_terms
from excavator_env.integrate import n_substeps
from excavator_env.params import get_machine
from excavator_env.rollout import simulate_cycle
from experiments.batch import stack
from experiments.config import BenchmarkConfig, RunConfig, dump_config
from experiments.evaluate import run_in_env
from experiments.plots import (
    plot_energy_tracking,
    plot_learned_commands,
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
WORKERS = min(2, os.cpu_count() or 1)  # processes compiling the groups side by side
CACHE_SETTINGS = ("jax_compilation_cache_dir", "jax_compilation_cache_max_size",
                  "jax_persistent_cache_min_compile_time_secs")  # fmt: skip
VERSIONED = ("jax", "jaxlib", "equinox", "numpy", "gymnasium", "control")


@partial(jax.jit, static_argnames=("circuit", "control_dt", "n_sub", "pump_law"))
def _batched_series(circuit, machine, op, x_ref, v_ref, theta0, speed, control_dt, n_sub,
                    pump_law, pump_params):  # fmt: skip
    """Timeseries of :func:`simulate_cycle` for a batch of runs (every array argument with a
    leading axis: :func:`experiments.batch.stack`)."""

    def one(m, o, xr, vr, th, sp, pp):
        return simulate_cycle(circuit, m, o, xr, vr, th, sp, control_dt, n_sub, pump_law,
                              pp)[2]  # fmt: skip

    return jax.vmap(one)(machine, op, x_ref, v_ref, theta0, speed, pump_params)


def run_batch(configs: list[RunConfig]) -> list[Run]:
    """Simulate tracking runs of one circuit, pump law and step (any machines, cycles and
    settings) in one vmapped program; the runs in config order."""
    inputs = [tracking_inputs(c) for c in configs]
    first = inputs[0]
    control_dt = configs[0].integrator.control_dt
    n_sub = n_substeps(control_dt, configs[0].integrator.sim_dt)
    n_max = max(i.cycle.n_steps for i in inputs)

    def padded(array: np.ndarray, mode: str) -> np.ndarray:
        return np.pad(array, ((0, n_max - array.shape[0]), (0, 0)), mode=mode)

    x_ref = jnp.asarray(np.stack([padded(i.cycle.x_ref, "edge") for i in inputs]))
    v_ref = jnp.asarray(np.stack([padded(i.cycle.v_ref, "constant") for i in inputs]))
    machine, op, theta0, speed, pump_params = (
        stack([getattr(i, name) for i in inputs])
        for name in ("machine", "operator", "theta0", "speed", "pump_params")
    )  # fmt: skip
    series = _batched_series(
        first.circuit, machine, op, x_ref, v_ref, theta0, speed, control_dt, n_sub,
        first.pump_law, pump_params,
    )  # fmt: skip
    host = jax.device_get(series)
    return [
        run_from_series(c, i.cycle, jax.tree.map(lambda leaf, k=k: leaf[k], host))
        for k, (c, i) in enumerate(zip(configs, inputs, strict=True))
    ]


def episode_return(run: Run) -> float:
    """The environment's undiscounted return of the run (its ``reward`` section's weights),
    with the terminal penalty where an env episode terminated (a learned policy's may)."""
    machine = get_machine(run.config.machine.name)
    rw = reward_params(machine, run.config.integrator.control_dt, run.config.reward.model_dump())
    energies = {k: jnp.asarray(run.series[f"energy_{k}"]) for k in LEDGER_KEYS}
    n = len(run.series["x"])
    error = (run.series["x"] - run.x_ref) / np.asarray(machine.linkage.cylinder_stroke)
    terminated = jnp.asarray(run.series.get("terminated", np.zeros(n, bool)))
    steps_left = jnp.asarray(run.cycle.n_steps - np.arange(n))  # this step's and those after
    terms = reward_terms(rw, energies, jnp.asarray(error), terminated, steps_left)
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


def _simulate(configs: list[RunConfig]) -> list[Run]:
    """The runs of one task in one vmapped program: learned strategies' and oracles' in the env's
    own loop (:func:`experiments.evaluate.run_in_env`), any other's in the rollout
    (:func:`run_batch`)."""
    if STRATEGIES[configs[0].strategy].kind in ("learned", "oracle"):
        return run_in_env(configs)
    return run_batch(configs)


def _simulate_task(groups: list[list[RunConfig]]) -> list[list[Run]]:
    """Groups that compile to one program (:func:`_program`: both machines, a tuned constant
    beside its baseline), in one vmapped run."""
    runs = _simulate([config for configs in groups for config in configs])
    out, start = [], 0
    for configs in groups:
        out.append(runs[start : start + len(configs)])
        start += len(configs)
    return out


ENV_PROGRAM = "env"  # the key of a program that runs the env's episode loop (run_in_env)


def _program(configs: list[RunConfig]) -> tuple:
    """What a group compiles: groups with the same key share one program. The machines'
    parameters and a tuned constant's setting are traced values; a learned strategy's
    checkpoints have one shape on every machine, and its channel's oracle runs beside it (the
    env's loop, :func:`experiments.evaluate.run_in_env`)."""
    s = STRATEGIES[configs[0].strategy]
    if s.kind in ("learned", "oracle"):
        return (ENV_PROGRAM, s.circuit, s.action_mode)
    return (s.circuit, None if s.pump_law is None else s.pump_law.__name__)


def _worker_init(cache: dict) -> None:
    """A worker compiles into the caller's persistent compilation cache, if it has one."""
    for key, value in cache.items():
        jax.config.update(key, value)


def run_benchmark(
    config: BenchmarkConfig, progress: bool = True, workers: int = WORKERS
) -> tuple[list[dict], list[Run]]:
    """Records (machine, strategy, cycle, seed order; the bound last per machine) and runs.

    The groups (machine x strategy) that compile to one program (:func:`_program`: both
    machines, a tuned constant beside its baseline) form a task, run as one vmapped call;
    compiling is most of the benchmark's time, so ``workers`` processes take the tasks in
    turn. The numbers do not depend on which process ran a task."""
    groups: dict[tuple[str, str], list[RunConfig]] = defaultdict(list)
    for rc in config.runs():
        groups[(rc.machine.name, rc.strategy)].append(rc)
    tasks: dict[tuple, list[tuple[str, str]]] = defaultdict(list)
    for key, configs in groups.items():
        tasks[_program(configs)].append(key)
    # the env's episode programs compile longest (about twice a rollout's): they go first, so
    # the short ones fill in beside them
    order = sorted(tasks, key=lambda program: program[0] != ENV_PROGRAM)
    tasks = {program: tasks[program] for program in order}
    work = [[groups[key] for key in keys] for keys in tasks.values()]
    bar = partial(tqdm, total=len(work), desc="benchmark", unit="program", disable=not progress)
    if workers > 1:
        context = multiprocessing.get_context("spawn")  # a fresh JAX per worker, never forked
        cache = {k: jax.config.values[k] for k in CACHE_SETTINGS}
        with ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                 initializer=_worker_init, initargs=(cache,)) as pool:  # fmt: skip
            done = list(bar(pool.map(_simulate_task, work)))
    else:
        done = [_simulate_task(task) for task in bar(work)]
    by_group = {key: runs for keys, task in zip(tasks.values(), done, strict=True)
                for key, runs in zip(keys, task, strict=True)}  # fmt: skip
    runs: list[Run] = [run for key in groups for run in by_group[key]]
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


def _pump_command(run: Run) -> tuple[np.ndarray, str]:
    """The run's pump command over the cycle and its label: the drive speed [r/min] of an open
    centre, the displacement fraction of a variable pump."""
    n = len(run.series["x"])
    if run.config.circuit != "open_centre":
        return run.series["alpha"], "displacement [-]"
    if "speed" in run.series:  # an env episode records its drive speed
        speed = run.series["speed"]
    else:  # a rollout holds it constant
        speed = np.full(n, float(tracking_inputs(run.config).speed))
    return speed * 60.0 / (2.0 * np.pi), "drive speed [r/min]"


def _learned_panels(case_runs: list[Run], dt: float) -> tuple[dict, dict]:
    """For :func:`plot_learned_commands`: each learned run of a case beside the first tuned
    constant it is compared with and its oracle, where those ran too."""
    by_name = {r.config.strategy: r for r in case_runs}
    panels, labels = {}, {}
    for name in by_name:
        strategy = STRATEGIES[name]
        if strategy.kind != "learned":
            continue
        lines = {}
        for shown in (name, *strategy.against[:1], strategy.oracle):
            if shown in by_name:
                r = by_name[shown]
                command, labels[name] = _pump_command(r)
                t = (np.arange(len(command)) + 1) * dt
                lines[shown] = (t, command, r.series["p_pump"] - r.series["p_ls"])
        panels[name] = lines
    return panels, labels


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
                (np.arange(len(r.series["x"])) + 1) * dt,  # a terminated episode ends early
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
        panels, labels = _learned_panels(case_runs, dt)
        if panels:
            path = os.path.join(out_dir, f"learned_commands_{machine}_{cycle}.png")
            title = f"{machine} / {cycle}: learned commands, tuned constants and oracles"
            plot_learned_commands(panels, labels, path, title)
