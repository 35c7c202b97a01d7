"""Running a sweep's trials: which trials share one compiled program, and a group of them run.

A ``run`` trial's traced values (machine and its parameters, controller settings, operator
gains, reward weights, cycle, seed) are data to one vmapped program, the benchmark's
(:func:`experiments.benchmark.run_batch`, or the env's loop for learned strategies and
oracles); what it compiles is static (the strategy's circuit and pump law or action mode, and
``integrator``): trials that agree there form one group. A ``train`` trial is one
``excavator-gym train`` run; ``jax_ppo`` trials that differ only in their seed are one
seed-batched run (the trainer's seed axis, :func:`experiments.train.train_seeds`). A group that
fails is retried trial by trial, so one bad trial is recorded with its error and the others
still run.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np

from experiments.config import RunConfig, dump_config
from experiments.sweeps.config import Trial
from experiments.train_config import TrainConfig

TRIALS_DIR = "trials"  # DIR/trials/<id>/: each trial's own run directory


def trial_dir(out_dir: str, trial: Trial) -> str:
    return os.path.join(out_dir, TRIALS_DIR, trial.id)


def group_key(kind: str, trial: Trial) -> tuple:
    """Trials with the same key run as one vmapped program (``run``); a training run alone."""
    if kind == "train":
        config = TrainConfig.model_validate(trial.config)
        if config.algorithm.name != "jax_ppo":
            return ("train", trial.id)
        unseeded = config.model_copy(update={"train": config.train.model_copy(update={"seed": 0})})
        return ("jax_ppo", dump_config(unseeded))  # seeds alone differ: the trainer's seed axis
    from baselines import STRATEGIES
    from excavator_env.cycles import CYCLE_KINDS
    from experiments.benchmark import _program

    config = RunConfig.model_validate(trial.config)
    if CYCLE_KINDS[config.cycle] != "tracking" or STRATEGIES[config.strategy].kind == "bound":
        return ("alone", trial.id)  # rig and bench cycles: one run_simulation each
    integrator = config.integrator
    return (*_program([config]), integrator.control_dt, integrator.sim_dt)


def metric_value(record: dict[str, Any], dotted: str) -> float:
    """A metric of a result record by dotted path (a bool as 0/1)."""
    node: Any = record
    for key in dotted.split("."):
        node = node[key]
    return float(node)


def _run_records(configs: list[RunConfig]) -> list[dict[str, Any]]:
    """The result records of ``run`` trials in one program (or one ``run_simulation``)."""
    from experiments.benchmark import _sha, _simulate, episode_return
    from experiments.simulate import result_record, run_simulation

    if len(configs) == 1 and group_key("run", _as_trial(configs[0]))[0] == "alone":
        runs = [run_simulation(configs[0])]
    else:
        runs = _simulate(configs)
    records = []
    for run in runs:
        record = result_record(run, _sha(run.config))
        if run.x_ref is not None:
            record["episode_return"] = episode_return(run)
        records.append(record)
    return records


def _as_trial(config: RunConfig) -> Trial:
    return Trial(id="-", axes={}, seed=config.seed, config=config.model_dump(mode="json"))


def _finish(record: dict[str, Any], metrics: list[str], wall: float) -> dict[str, Any]:
    """A trial's outcome from its record: the metrics, or an error if one is not finite."""
    values = {name: metric_value(record, name) for name in metrics}
    bad = [name for name, value in values.items() if not np.isfinite(value)]
    if bad:
        return {"status": "error", "error": f"non-finite metrics {bad}", "metrics": values,
                "wall_s": wall}  # fmt: skip
    return {"status": "ok", "error": None, "metrics": values, "wall_s": wall}


def _failed(err: BaseException, wall: float) -> dict[str, Any]:
    lines = traceback.format_exception_only(type(err), err)
    return {"status": "error", "error": "".join(lines).strip(), "metrics": {}, "wall_s": wall}


def run_group(
    kind: str,
    trials: list[Trial],
    out_dir: str,
    metrics: list[str],
    report: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run one group; each trial's outcome (``status``, ``error``, ``metrics``, ``wall_s``: the
    group's wall time), its run directory written. ``report`` (a ``train`` trial's) gets each
    evaluation's record as training goes."""
    start = time.perf_counter()
    for trial in trials:
        os.makedirs(trial_dir(out_dir, trial), exist_ok=True)
    try:
        if kind == "train":
            records = _train_records(trials, out_dir, report)
        else:
            records = _run_records([RunConfig.model_validate(t.config) for t in trials])
    except Exception as err:  # recorded per trial: the sweep goes on
        if len(trials) > 1:  # find which trial fails: each alone
            return [r for t in trials for r in run_group(kind, [t], out_dir, metrics, report)]
        return [_failed(err, time.perf_counter() - start)]
    wall = time.perf_counter() - start
    outcomes = []
    for trial, record in zip(trials, records, strict=True):
        if kind == "run":
            directory = trial_dir(out_dir, trial)
            with open(os.path.join(directory, "config.resolved.yaml"), "w") as fh:
                fh.write(dump_config(RunConfig.model_validate(trial.config)))
            with open(os.path.join(directory, "result.json"), "w") as fh:
                json.dump(record, fh, indent=2)
        outcomes.append(_finish(record, metrics, wall))
    return outcomes


def _train_records(
    trials: list[Trial], out_dir: str, report: Callable[[dict[str, Any]], None] | None
) -> list[dict[str, Any]]:
    """``train`` trials: one run, or ``jax_ppo`` seeds in one seed-batched program."""
    from experiments.train import train, train_seeds

    configs = [TrainConfig.model_validate(t.config) for t in trials]
    directories = [trial_dir(out_dir, t) for t in trials]
    if len(trials) == 1:
        return [train(configs[0], directories[0], on_evaluation=report)]
    return train_seeds(configs, directories)
