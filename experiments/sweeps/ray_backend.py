"""The Ray backend: every trial a Ray Tune trial, on a running cluster (``--address``) or on a
local Ray instance that the sweep starts.

``ray[tune]`` is an optional extra (``pip install -e ".[ray]"``); every worker needs this
package installed, and the sweep's ``--out`` on a file system the workers share, since each
trial writes its run directory and ``trial.json`` there as it finishes (so a sweep started again
skips it). A ``train`` trial reports each evaluation to Tune as it trains, so a scheduler
(``asha`` in the sweep config) can stop it there; it is then recorded as ``stopped``, with the
metrics of its last evaluation.
"""

from __future__ import annotations

import json
import os
from typing import Any

import jax

from experiments.benchmark import CACHE_SETTINGS
from experiments.sweeps.config import AshaSection, Trial
from experiments.sweeps.local import OnDone
from experiments.sweeps.trials import metric_value, run_group

BACKEND = "ray"
OUTCOME = "sweep_outcome"  # the final report's key holding the trial's outcome (JSON)


def _ray_trial(param: dict[str, Any]) -> None:
    """One Tune trial: run it, write its run directory and ``trial.json``, report its outcome."""
    from ray import tune

    from experiments.sweeps.results import write_trial

    for key, value in param["jax_cache"].items():  # the caller's persistent compile cache
        jax.config.update(key, value)
    trial, metrics = Trial.model_validate(param["trial"]), param["metrics"]

    def report(record: dict[str, Any]) -> None:  # an evaluation during training
        tune.report({name: metric_value(record, name) for name in metrics})

    kind = param["kind"]
    (outcome,) = run_group(kind, [trial], param["out_dir"], metrics,
                           report if kind == "train" else None)  # fmt: skip
    write_trial(param["out_dir"], trial, outcome, BACKEND)
    tune.report({**outcome["metrics"], OUTCOME: json.dumps(outcome)})


def run_ray(
    kind: str,
    trials: list[Trial],
    out_dir: str,
    metrics: list[str],
    address: str | None,
    asha: AshaSection | None,
    progress: bool,
    on_done: OnDone,
) -> None:
    """Run ``trials`` as Tune trials (one CPU each); ``on_done`` for each when Tune returns."""
    try:
        import ray
        from ray import tune
    except ImportError as err:
        raise ValueError('--backend ray: needs Ray Tune; pip install -e ".[ray]"') from err

    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)  # fmt: skip
    scheduler = None
    if asha is not None:
        scheduler = tune.schedulers.ASHAScheduler(
            metric=asha.metric, mode=asha.mode, grace_period=asha.grace_evaluations,
            reduction_factor=asha.reduction_factor,
        )  # fmt: skip
    out_dir = os.path.abspath(out_dir)
    space = {"trial": tune.grid_search([t.model_dump(mode="json") for t in trials]),
             "kind": kind, "out_dir": out_dir, "metrics": metrics,
             "jax_cache": {k: jax.config.values[k] for k in CACHE_SETTINGS}}  # fmt: skip
    storage = os.path.join(out_dir, "ray")
    tuner = tune.Tuner(
        tune.with_resources(_ray_trial, {"cpu": 1}),
        param_space=space,
        tune_config=tune.TuneConfig(scheduler=scheduler, reuse_actors=True),
        run_config=tune.RunConfig(storage_path=storage, name="tune", verbose=int(progress)),
    )
    try:
        for result in tuner.fit():
            trial = Trial.model_validate(result.config["trial"])
            on_done(trial, _outcome(result, metrics), BACKEND)
    finally:
        if started:
            ray.shutdown()


def _outcome(result: Any, metrics: list[str]) -> dict[str, Any]:
    """A Tune result as a trial's outcome: its own final report, an error, or a stop."""
    reported = result.metrics or {}
    if OUTCOME in reported:
        return json.loads(reported[OUTCOME])
    if result.error is not None:
        return {"status": "error", "error": str(result.error).strip(), "metrics": {},
                "wall_s": reported.get("time_total_s")}  # fmt: skip
    return {"status": "stopped", "error": None, "wall_s": reported.get("time_total_s"),
            "metrics": {name: reported[name] for name in metrics if name in reported}}  # fmt: skip
