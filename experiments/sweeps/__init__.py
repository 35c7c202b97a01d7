"""``excavator-gym sweep``: any config field x seeds, vmapped in one process or as Ray Tune
trials (docs/sweeps.md).

:func:`run_sweep` expands the sweep config into trials (:mod:`.config`), skips those a
previous start with the same ``--out`` finished (:mod:`.results`), runs the rest on the local
backend (:mod:`.local`, groups of one compiled program, :mod:`.trials`) or on Ray
(:mod:`.ray_backend`), and writes ``results.json``, ``results.csv`` and the plots
(:mod:`.plots`).
"""

from __future__ import annotations

import os
from collections import defaultdict
from typing import Any

from experiments.sweeps.config import SweepConfig, Trial, expand, load_sweep, sweep_sha
from experiments.sweeps.plots import plot_axis, plot_pareto
from experiments.sweeps.results import finished, open_run_dir, write_results, write_trial
from experiments.sweeps.trials import group_key

BACKENDS = ("local", "ray")
PARETO_PLOT = "pareto.png"
LEGEND_MAX = 8  # [values] an axis with at most this many colours the Pareto plot's points


def run_sweep(
    path: str,
    overrides: list[str],
    out_dir: str,
    backend: str = "local",
    address: str | None = None,
    workers: int = 2,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the sweep in file ``path`` into ``out_dir`` (resuming what a start there finished);
    returns the ``results.json`` document."""
    if backend not in BACKENDS:
        raise ValueError(f"--backend: unknown {backend!r}; known: {list(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ValueError("--address: connects to a Ray cluster; give --backend ray with it")
    if workers < 1:
        raise ValueError(f"--workers: must be >= 1, got {workers}")
    sweep, base = load_sweep(path, overrides)
    trials = expand(sweep, base)
    sha = sweep_sha(sweep, base)
    open_run_dir(out_dir, sweep, base, sha)
    rows = {trial_id: row for trial_id, row in finished(out_dir, trials).items()}
    pending = [t for t in trials if t.id not in rows]

    def on_done(trial: Trial, outcome: dict[str, Any], name: str) -> None:
        if trial.id not in rows:  # a rerun group's finished trials keep their rows
            rows[trial.id] = write_trial(out_dir, trial, outcome, name)

    kind = sweep.base.kind
    if pending and backend == "local":
        from experiments.sweeps.local import run_local

        run_local(kind, _groups(kind, trials, pending), out_dir, sweep.metrics, workers,
                  progress, on_done)  # fmt: skip
    elif pending:
        from experiments.sweeps.ray_backend import run_ray

        run_ray(kind, pending, out_dir, sweep.metrics, address, sweep.asha, progress, on_done)
    ordered = [rows[t.id] for t in trials]
    document = write_results(out_dir, sweep, ordered, sha)
    write_plots(out_dir, sweep, ordered)
    return document


def _groups(kind: str, trials: list[Trial], pending: list[Trial]) -> list[list[Trial]]:
    """The groups (one compiled program each) holding a pending trial, whole."""
    groups: dict[tuple, list[Trial]] = defaultdict(list)
    for trial in trials:
        groups[group_key(kind, trial)].append(trial)
    waiting = {t.id for t in pending}
    return [g for g in groups.values() if any(t.id in waiting for t in g)]


def _numeric(values: list[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def write_plots(out_dir: str, sweep: SweepConfig, rows: list[dict[str, Any]]) -> list[str]:
    """The Pareto plot of the first two metrics (one per setting of the non-numeric axes, such
    as the machine: a front across machines would compare unlike things), and the first metric
    against each numeric axis; the paths written."""
    numeric = {k: _numeric([r["axes"][k] for r in rows]) for k in sweep.axes}
    facets = [k for k in sweep.axes if not numeric[k]]
    label = next((k for k, a in sweep.axes.items()
                  if numeric[k] and a.is_grid and len(a.grid) <= LEGEND_MAX), None)  # fmt: skip
    paths = []
    if len(sweep.metrics) >= 2:
        by_facet: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
        for row in rows:
            by_facet[tuple(str(row["axes"][k]) for k in facets)].append(row)
        for facet, members in by_facet.items():
            name = "_".join(facet).replace("/", "_")
            paths.append(os.path.join(out_dir, f"pareto_{name}.png" if name else PARETO_PLOT))
            title = ", ".join(f"{k} = {v}" for k, v in zip(facets, facet, strict=True))
            plot_pareto(members, sweep.metrics[0], sweep.metrics[1], paths[-1], label, title)
    for axis in sweep.axes:
        if numeric[axis] and len({row["axes"][axis] for row in rows}) >= 2:
            paths.append(os.path.join(out_dir, f"axis_{axis.replace('.', '_')}.png"))
            plot_axis(rows, axis, sweep.metrics[0], paths[-1])
    return paths
