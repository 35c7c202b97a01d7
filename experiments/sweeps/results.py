"""A sweep's run directory: each trial's outcome as it finishes, and the sweep's tables.

``DIR/manifest.json`` (the sweep's SHA-256, versions, git commit), ``DIR/sweep.resolved.yaml``,
``DIR/trials/<id>/trial.json`` per finished trial (written last, atomically: its presence is
what "finished" means when a sweep is started again), and ``DIR/results.json`` /
``DIR/results.csv`` with a row per trial: its resolved config, axis values, seed, metrics, wall
time, backend and status (``ok``, ``error`` with the error, or ``stopped`` by a scheduler).
"""

from __future__ import annotations

import csv
import json
import os
from typing import Any

import yaml

from experiments.sweeps.config import SweepConfig, Trial
from experiments.sweeps.trials import TRIALS_DIR

SWEEP_SCHEMA = "excavator-gym/sweep/v1"
TRIAL_FILE = "trial.json"
MANIFEST_FILE = "manifest.json"


def open_run_dir(out_dir: str, sweep: SweepConfig, base: dict[str, Any], sha: str) -> None:
    """Create ``out_dir`` for this sweep, or check that it holds this sweep (to resume)."""
    from experiments.simulate import versions
    from experiments.train import _git_commit

    path = os.path.join(out_dir, MANIFEST_FILE)
    if os.path.isfile(path):
        with open(path) as fh:
            held = json.load(fh).get("sweep_sha256")
        if held != sha:
            raise ValueError(f"--out {out_dir}: holds another sweep (sha256 {held}); give a new "
                             "directory, or the same sweep config to resume it")  # fmt: skip
        return
    os.makedirs(os.path.join(out_dir, TRIALS_DIR), exist_ok=True)
    with open(os.path.join(out_dir, "sweep.resolved.yaml"), "w") as fh:
        yaml.safe_dump({"sweep": sweep.model_dump(mode="json"), "base": base}, fh, sort_keys=True)
    manifest = {"schema": SWEEP_SCHEMA, "sweep_sha256": sha, "git_commit": _git_commit(),
                "versions": versions()}  # fmt: skip
    with open(path, "w") as fh:
        json.dump(manifest, fh, indent=2)


def finished(out_dir: str, trials: list[Trial]) -> dict[str, dict[str, Any]]:
    """The outcomes of the trials that finished in an earlier start, by id."""
    done = {}
    for trial in trials:
        path = os.path.join(out_dir, TRIALS_DIR, trial.id, TRIAL_FILE)
        if os.path.isfile(path):
            with open(path) as fh:
                done[trial.id] = json.load(fh)
    return done


def write_trial(out_dir: str, trial: Trial, outcome: dict[str, Any], backend: str) -> dict:
    """Record a finished trial (``outcome``: status, error, metrics, wall_s) as its row."""
    row = {"id": trial.id, "axes": trial.axes, "seed": trial.seed, **outcome,
           "backend": backend, "run_dir": os.path.join(TRIALS_DIR, trial.id),
           "config": trial.config}  # fmt: skip
    directory = os.path.join(out_dir, TRIALS_DIR, trial.id)
    os.makedirs(directory, exist_ok=True)
    temporary = os.path.join(directory, TRIAL_FILE + ".tmp")
    with open(temporary, "w") as fh:
        json.dump(row, fh, indent=2)
    os.replace(temporary, os.path.join(directory, TRIAL_FILE))  # atomic: finished or not
    return row


def write_results(
    out_dir: str, sweep: SweepConfig, rows: list[dict[str, Any]], sha: str
) -> dict[str, Any]:
    """``results.json`` and ``results.csv`` from every trial's row, in trial order."""
    document = {"schema": SWEEP_SCHEMA, "sweep_sha256": sha, "metrics": sweep.metrics,
                "axes": list(sweep.axes), "trials": rows}  # fmt: skip
    with open(os.path.join(out_dir, "results.json"), "w") as fh:
        json.dump(document, fh, indent=2)
    names = ["id", "status", "backend", "seed", "wall_s", *sweep.axes, *sweep.metrics, "error"]
    with open(os.path.join(out_dir, "results.csv"), "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(names)
        for row in rows:
            writer.writerow([
                row["id"], row["status"], row["backend"], row["seed"], row["wall_s"],
                *(row["axes"][k] for k in sweep.axes),
                *(row["metrics"].get(m) for m in sweep.metrics), row["error"] or "",
            ])  # fmt: skip
    return document
