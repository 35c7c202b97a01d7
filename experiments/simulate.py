"""The ``simulate`` runner: one machine, circuit, strategy and cycle, written to a run directory."""

import csv
import hashlib
import json
import os
import platform
from dataclasses import dataclass
from types import ModuleType
from typing import NamedTuple

import equinox as eqx
import jax
import numpy as np
from jax import Array
from jax import numpy as jnp

import excavator_env
from baselines import STRATEGIES
from baselines.learned import POLICY_DIR, checkpoint_dir
from baselines.oracle import ORACLE_METHOD, load_oracle, shipped_fingerprint
from baselines.tuned import TUNED_ON, Controls, load_tuned, within_budget
from controllers import operator
from excavator_env.circuits import get_circuit
from excavator_env.cycles import (
    CYCLE_KINDS,
    SPOOL_CYCLES,
    BenchCycle,
    Cycle,
    SpoolCycle,
    get_bench_cycle,
    get_cycle,
)  # fmt: skip
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.energy import LEDGER_KEYS, SHARE_KEYS, shares
from excavator_env.integrate import n_substeps
from excavator_env.params import ACTUATORS, get_machine
from excavator_env.params.types import BenchParams, MachineParams
from excavator_env.rollout import simulate_bench_cycle, simulate_cycle, simulate_spool_cycle
from experiments.config import GAIN_FIELDS, RunConfig, apply_overrides, dump_config
from experiments.plots import plot_power_distribution, plot_rig, plot_strokes

RESULT_SCHEMA = "excavator-gym/result/v1"


@dataclass(frozen=True)
class Run:
    """A finished simulation: its config, cycle, ledger [J] and timeseries (numpy)."""

    config: RunConfig
    cycle: Cycle | SpoolCycle | BenchCycle
    ledger: dict[str, float]
    series: dict[str, np.ndarray]

    @property
    def x_ref(self) -> np.ndarray | None:
        """[m] reference strokes (n_steps, 3) of a tracking cycle, else None (open loop)."""
        if not isinstance(self.cycle, Cycle):
            return None
        return self.cycle.x_ref[: len(self.series["x"])]  # a learned episode may end early


def build_machine(config: RunConfig) -> MachineParams | BenchParams:
    """The machine's (or rig's) parameter set with the config's overrides applied."""
    return apply_overrides(get_machine(config.machine.name), config.machine.params)


def operator_params(config: RunConfig, machine: MachineParams) -> operator.OperatorParams:
    """Default operator gains for the machine, with the config's gains where given."""
    params = operator.default_params(machine, config.circuit)
    if config.operator.gain is not None:
        params = eqx.tree_at(lambda p: p.gain, params, jnp.full(3, config.operator.gain))
    if config.operator.integral_gain is not None:
        gains = jnp.full(3, config.operator.integral_gain)
        params = eqx.tree_at(lambda p: p.integral_gain, params, gains)
    return params


def pump_controller(config: RunConfig, machine: MachineParams) -> tuple[ModuleType | None, object]:
    """The strategy's pump law (an ``init``/``update`` module) and its params, or ``None``."""
    pump_law = STRATEGIES[config.strategy].pump_law
    if pump_law is None:
        return None, None
    params = pump_law.default_params(machine, config.machine.name)
    section = config.controller
    values = dict(section.params)
    if section.gain_scale != 1.0:
        for name in GAIN_FIELDS[pump_law.__name__]:
            values[name] = section.gain_scale * values.get(name, getattr(params, name))
    for name, value in values.items():  # a Python float, as the designed law's: one program
        params = eqx.tree_at(lambda p, n=name: getattr(p, n), params, float(value))
    return pump_law, params


class TrackingInputs(NamedTuple):
    """What :func:`simulate_cycle` takes for a tracking run: static arguments and arrays."""

    circuit: ModuleType
    pump_law: ModuleType | None
    cycle: Cycle
    machine: MachineParams
    operator: operator.OperatorParams
    theta0: Array
    speed: Array
    pump_params: object


def tracking_inputs(config: RunConfig) -> TrackingInputs:
    """The machine, cycle, controllers and start pose of a tracking-cycle run."""
    machine = build_machine(config)
    cycle = get_cycle(config.cycle, machine, config.integrator.control_dt)
    pump_law, pump_params = pump_controller(config, machine)
    controls = Controls(machine, pump_params, jnp.asarray(machine.drive.speed_nominal))
    settings = STRATEGIES[config.strategy].tuned
    if settings:  # the operator and the cycle stay the machine's as built
        controls = load_tuned(config.strategy, config.machine.name).apply(settings, controls)
    return TrackingInputs(
        circuit=get_circuit(config.circuit),
        pump_law=pump_law,
        cycle=cycle,
        machine=controls.machine,
        operator=operator_params(config, machine),
        theta0=jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0])),
        speed=controls.speed,
        pump_params=controls.pump_params,
    )


def run_from_series(config: RunConfig, cycle: Cycle | SpoolCycle | BenchCycle, series) -> Run:
    """A :class:`Run` from a rollout's timeseries (first ``cycle.n_steps`` rows); the ledger is
    the float64 sum of the intervals' energies, so ``timeseries.csv`` integrates to it exactly."""
    n = cycle.n_steps
    host = jax.device_get(series)
    flat = {k: np.asarray(v)[:n] for k, v in host.items() if k != "ledger_step"}
    for key, value in host["ledger_step"].items():
        flat[f"energy_{key}"] = np.asarray(value)[:n]
    ledger = {k: float(np.sum(flat[f"energy_{k}"], dtype=np.float64)) for k in LEDGER_KEYS}
    return Run(config, cycle, ledger, flat)


def run_simulation(config: RunConfig) -> Run:
    """Simulate the configured cycle; deterministic for a given config."""
    control_dt, sim_dt = config.integrator.control_dt, config.integrator.sim_dt
    n_sub = n_substeps(control_dt, sim_dt)
    kind = CYCLE_KINDS[config.cycle]
    if STRATEGIES[config.strategy].kind in ("learned", "oracle"):
        from experiments.evaluate import run_in_env  # it builds on this module

        return run_in_env([config])[0]
    if kind == "tracking":
        inp = tracking_inputs(config)
        _, _, series = simulate_cycle(
            inp.circuit, inp.machine, inp.operator, jnp.asarray(inp.cycle.x_ref),
            jnp.asarray(inp.cycle.v_ref), inp.theta0, inp.speed, control_dt, n_sub, inp.pump_law,
            inp.pump_params,
        )  # fmt: skip
        return run_from_series(config, inp.cycle, series)
    machine = build_machine(config)
    circuit = get_circuit(config.circuit)
    if kind == "rig":
        cycle = get_bench_cycle(config.cycle, control_dt)
        _, _, series = simulate_bench_cycle(circuit, machine, cycle, n_sub)
        series = {k: v for k, v in series.items() if k != "state"}
        series["load_pressure_cmd"] = jnp.asarray(cycle.load_pressure)
        series["spool_cmd"] = jnp.asarray(cycle.spool)
        return run_from_series(config, cycle, series)
    pump_law, pump_params = pump_controller(config, machine)
    cycle = SPOOL_CYCLES[config.cycle](control_dt)
    _, _, series = simulate_spool_cycle(
        circuit, machine, jnp.asarray(cycle.spool), cycle.start_angles(machine),
        jnp.asarray(machine.drive.speed_nominal), control_dt, n_sub, pump_law, pump_params,
    )  # fmt: skip
    return run_from_series(config, cycle, series)


def tracking(run: Run) -> dict | None:
    """:func:`tracking_of` the run's strokes; None for an open-loop cycle, which has no
    reference."""
    if run.x_ref is None:
        return None
    stroke = np.asarray(build_machine(run.config).linkage.cylinder_stroke)
    return tracking_of(run.series["x"], run.x_ref, stroke)


def tracking_of(x: np.ndarray, x_ref: np.ndarray, stroke: np.ndarray) -> dict:
    """RMS and max stroke error [m] over all actuators and per actuator, and the worst
    actuator's RMS and max as shares of its stroke (DESIGN.md's bound: 0.03 and 0.10), from
    strokes and references [m] (n_steps, 3) and the strokes' lengths [m] (3,)."""
    err = x - x_ref
    per_max = np.abs(err).max(axis=0)
    per_rms = np.sqrt(np.mean(err**2, axis=0))
    return {
        "rms_share_of_stroke": float(np.max(per_rms / stroke)),
        "max_share_of_stroke": float(np.max(per_max / stroke)),
        "rms_m": float(np.sqrt(np.mean(err**2))),
        "max_m": float(per_max.max()),
        "per_actuator_max_m": {a: float(v) for a, v in zip(ACTUATORS, per_max, strict=True)},
        "per_actuator_rms_m": {a: float(v) for a, v in zip(ACTUATORS, per_rms, strict=True)},
    }


def result_record(run: Run, config_sha256: str) -> dict:
    """The ``excavator-gym/result/v1`` record of a run."""
    cfg = run.config
    strategy = STRATEGIES[cfg.strategy]
    record = {
        "schema": RESULT_SCHEMA,
        "kind": strategy.kind,
        "machine": cfg.machine.name,
        "circuit": cfg.circuit,
        "strategy": cfg.strategy,
        "cycle": cfg.cycle,
        "seed": cfg.seed,
        "duration_s": run.cycle.duration,
        "control_dt": cfg.integrator.control_dt,
        "sim_dt": cfg.integrator.sim_dt,
        "energy_J": {k: run.ledger[k] for k in LEDGER_KEYS},
        "share_of_input": shares(run.ledger),
        "tracking": tracking(run),
        "config_sha256": config_sha256,
        "versions": versions(),
    }
    if record["tracking"] is not None:
        record["within_tracking_budget"] = within_budget(record["tracking"])
    if strategy.kind in ("learned", "oracle"):  # an env episode, which may terminate
        fields = learned_fields if strategy.kind == "learned" else oracle_fields
        record[strategy.kind] = fields(run)
        record["duration_s"] = len(run.series["x"]) * cfg.integrator.control_dt
        record["terminated"] = bool(np.any(run.series["terminated"]))
        record["within_tracking_budget"] &= not record["terminated"]
    if strategy.tuned:
        tuned = load_tuned(cfg.strategy, cfg.machine.name)
        first = strategy.tuned[0]
        record["tuned"] = {"setting": first.key, "unit": first.unit, "value": tuned.value,
                           "on_floor": tuned.on_floor, "values": tuned.values,
                           "on_bound": tuned.on_bound, "tuned_on": TUNED_ON}  # fmt: skip
    return record


def learned_fields(run: Run) -> dict:
    """What a learned strategy's record says of its policy: the checkpoint, what and how long
    it was trained on, whether this cycle was held out, and whether the episode terminated."""
    directory = checkpoint_dir(run.config.strategy, run.config.machine.name)
    with open(directory / "policy.json") as fh:
        meta = json.load(fh)
    return {
        "checkpoint": directory.relative_to(POLICY_DIR.parent.parent).as_posix(),
        "algorithm": meta["algorithm"], "trained_steps": meta["trained_steps"],
        "trained_on": meta["cycle"], "held_out": run.config.cycle != meta["cycle"],
        "code_fingerprint": meta["code_fingerprint"],
    }  # fmt: skip


def oracle_fields(run: Run) -> dict:
    """What an oracle's record says of its search (:mod:`experiments.oracles`): the input it
    found (replayed here), each start's best within the budget, their spread, and the search's
    size."""
    cfg = run.config
    entry = load_oracle(cfg.strategy, cfg.machine.name, cfg.cycle)
    return {
        "found_input_J": entry["input_J"], "starts": entry["starts"],
        "spread_J": entry["spread_J"], "generations": entry["generations"],
        "evaluations": entry["evaluations"], "knots": len(entry["knots"]),
        "code_fingerprint": shipped_fingerprint(), "method": ORACLE_METHOD,
    }  # fmt: skip


def versions() -> dict[str, str]:
    """Versions and platform that a result record carries."""
    return {
        "excavator_env": excavator_env.__version__,
        "jax": jax.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def timeseries_rows(run: Run) -> tuple[list[str], np.ndarray]:
    """Columns and rows of ``timeseries.csv`` (DESIGN.md section 7), one row per control_dt."""
    return series_rows(run.series, run.config.integrator.control_dt, run.x_ref)


def series_rows(
    s: dict[str, np.ndarray], dt: float, x_ref: np.ndarray | None
) -> tuple[list[str], np.ndarray]:
    """:func:`timeseries_rows` of a timeseries ``s`` (leading axis: control steps) at ``dt`` [s]
    with the reference strokes ``x_ref`` [m] (or None) of its steps."""
    n = len(s["p_pump"])
    columns = {"t": (np.arange(n) + 1) * dt}
    for key in ("p_pump", "p_ls", "q_pump", "alpha"):
        columns[key] = s[key]
    if "p_load" in s:  # a rig
        for i in range(s["p_load"].shape[1]):
            columns[f"p_load_s{i + 1}"] = s["p_load"][:, i]
            columns[f"q_s{i + 1}"] = s["q_sections"][:, i]
            columns[f"spool_s{i + 1}"] = s["spool_cmd"][:, i]
            columns[f"load_pressure_s{i + 1}"] = s["load_pressure_cmd"][:, i]
    else:
        for i, a in enumerate(ACTUATORS):
            columns[f"x_{a}"] = s["x"][:, i]
            columns[f"v_{a}"] = s["v"][:, i]
            columns[f"p_{a}_a"] = s["p_a"][:, i]
            columns[f"p_{a}_b"] = s["p_b"][:, i]
            columns[f"q_{a}"] = s["q_a"][:, i]
            columns[f"spool_{a}"] = s["spool_cmd"][:, i]
            if x_ref is not None:
                columns[f"x_ref_{a}"] = x_ref[:, i]
    for key in LEDGER_KEYS:
        columns[f"power_{key}"] = s[f"energy_{key}"] / dt  # mean power over the interval
    names = list(columns)
    return names, np.column_stack([np.broadcast_to(columns[c], (n,)) for c in names])


def write_csv(path: str, names: list[str], rows: list[list]) -> None:
    """A CSV file with a header row."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(names)
        writer.writerows(rows)


def write_run(run: Run, out_dir: str) -> dict:
    """Write config.resolved.yaml, result.json, timeseries.csv and the plots; return the record."""
    os.makedirs(out_dir, exist_ok=True)
    text = dump_config(run.config)
    with open(os.path.join(out_dir, "config.resolved.yaml"), "w") as fh:
        fh.write(text)
    record = result_record(run, hashlib.sha256(text.encode()).hexdigest())
    with open(os.path.join(out_dir, "result.json"), "w") as fh:
        json.dump(record, fh, indent=2)
    names, rows = timeseries_rows(run)
    write_csv(os.path.join(out_dir, "timeseries.csv"), names, rows.tolist())
    t = rows[:, 0]
    powers = {k: run.series[f"energy_{k}"] / run.config.integrator.control_dt for k in LEDGER_KEYS}
    title = f"{run.config.machine.name} / {run.config.strategy} / {run.config.cycle}"
    plot_power_distribution(t, powers, os.path.join(out_dir, "power_distribution.png"), title)
    if isinstance(run.cycle, BenchCycle):
        plot_rig(t, run.series, os.path.join(out_dir, "pressures_flows.png"), title)
    else:
        path = os.path.join(out_dir, "strokes.png")
        plot_strokes(t, run.series["x"], run.x_ref, path, title)
    return record


def format_table(record: dict) -> str:
    """The loss breakdown as a text table (energy [J] and share of input)."""
    energy, share = record["energy_J"], record["share_of_input"]
    lines = [f"{'category':15s} {'energy [J]':>12s} {'share':>8s}"]
    lines.append(f"{'input':15s} {energy['input']:12.1f} {1.0:8.3f}")
    for key in SHARE_KEYS:
        lines.append(f"{key:15s} {energy[key]:12.1f} {share[key]:8.3f}")
    lines.append(f"{'fluid_stored':15s} {energy['fluid_stored']:12.1f}")
    res = energy["residual"]
    lines.append(f"{'residual':15s} {res:12.1f} {res / energy['input']:8.4f}")
    tr = record["tracking"]
    if tr is None:
        lines.append("tracking: none (open-loop cycle)")
    else:
        lines.append(f"tracking: rms {tr['rms_m'] * 1e3:.2f} mm, max {tr['max_m'] * 1e3:.2f} mm")
    return "\n".join(lines)
