"""A policy checkpoint run as a controller over a tracking cycle: ``excavator-gym evaluate``, and
the ``eval.json`` that training writes.

A deterministic full-cycle episode from step 0, randomisation off, through the env's own step
(:func:`excavator_env.envs.episode.run_episode`), recorded as ``simulate`` records a run:
``result.json`` (schema ``excavator-gym/result/v1``, ``kind: learned``, with the return and
whether the episode terminated) and ``timeseries.csv``.
"""

from __future__ import annotations

import hashlib
import json
import os
from functools import partial
from typing import Any

import jax
import numpy as np
import yaml

from controllers import policy
from excavator_env.energy import LEDGER_KEYS, shares
from excavator_env.envs.core import EnvParams, Excavator, default_params
from excavator_env.envs.episode import run_episode
from experiments.plots import plot_power_distribution, plot_strokes
from experiments.simulate import RESULT_SCHEMA, series_rows, tracking_of, versions, write_csv


@partial(jax.jit, static_argnums=0)
def _episode(core: Excavator, params: EnvParams, controller: policy.PolicyParams):
    return run_episode(core, params, jax.random.PRNGKey(0), partial(policy.update, controller),
                       policy.init(controller))  # fmt: skip


def policy_episode(
    core: Excavator, params: EnvParams, controller: policy.PolicyParams
) -> dict[str, np.ndarray]:
    """The recorded episode (host arrays) of ``controller`` from the cycle's start, cut after
    its last step (the cycle's end, or the terminating step)."""
    return host_series(_episode(core, params, controller))


def host_series(episode: dict[str, Any]) -> dict[str, np.ndarray]:
    """A :func:`~excavator_env.envs.episode.run_episode` record as host arrays, cut after its
    last step, the ledger's steps as ``energy_<key>`` columns."""
    series = jax.device_get(episode)
    n = int(np.sum(series["alive"]))
    flat = {k: np.asarray(v)[:n] for k, v in series.items()
            if k not in ("ledger_step", "reward_terms", "return")}  # fmt: skip
    for key, value in series["ledger_step"].items():
        flat[f"energy_{key}"] = np.asarray(value)[:n]
    flat["return"] = float(series["return"])
    return flat


def episode_record(
    core: Excavator,
    params: EnvParams,
    series: dict[str, Any],
    strategy: str,
    seed: int,
    config_sha256: str,
) -> dict[str, Any]:
    """The ``result/v1`` record of a policy episode, with ``episode_return``, ``steps`` and
    ``terminated``."""
    n = len(series["reward"])
    ledger = {k: float(np.sum(series[f"energy_{k}"], dtype=np.float64)) for k in LEDGER_KEYS}
    stroke = np.asarray(params.machine.linkage.cylinder_stroke)
    return {
        "schema": RESULT_SCHEMA, "kind": "learned", "machine": core.machine_name,
        "circuit": core.circuit_name, "strategy": strategy, "cycle": core.cycle_name,
        "seed": seed, "duration_s": n * core.control_dt, "control_dt": core.control_dt,
        "sim_dt": core.sim_dt, "energy_J": ledger, "share_of_input": shares(ledger),
        "tracking": tracking_of(series["x"], np.asarray(params.x_ref)[:n], stroke),
        "episode_return": series["return"], "steps": n,
        "terminated": bool(np.any(series["terminated"])), "config_sha256": config_sha256,
        "versions": versions(),
    }  # fmt: skip


def load_controller(
    checkpoint: str, machine: str | None = None, cycle: str | None = None
) -> tuple[Excavator, EnvParams, policy.PolicyParams, dict[str, Any]]:
    """The env a checkpoint drives (its own, or another ``machine`` / ``cycle``), its params with
    the checkpoint's reward, and the controller; a mismatch is refused with its fields named."""
    controller, meta = policy.load(checkpoint)
    core = Excavator.make(machine or meta["machine"], meta["circuit"], cycle or meta["cycle"],
                          meta["action_mode"], meta["control_dt"], meta["sim_dt"])  # fmt: skip
    params = default_params(core, meta.get("reward"))
    policy.check_matches(meta, core, params.machine)
    return core, params, controller, meta


def write_evaluation(
    out_dir: str, core: Excavator, params: EnvParams, series: dict[str, Any], record: dict
) -> None:
    """``result.json``, ``timeseries.csv`` and the plots of an evaluated episode."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "result.json"), "w") as fh:
        json.dump(record, fh, indent=2)
    n = record["steps"]
    x_ref = np.asarray(params.x_ref)[:n]
    names, rows = series_rows(series, core.control_dt, x_ref)
    write_csv(os.path.join(out_dir, "timeseries.csv"), names, rows.tolist())
    t = rows[:, 0]
    powers = {k: series[f"energy_{k}"] / core.control_dt for k in LEDGER_KEYS}
    title = f"{core.machine_name} / {record['strategy']} / {core.cycle_name}"
    plot_power_distribution(t, powers, os.path.join(out_dir, "power_distribution.png"), title)
    plot_strokes(t, series["x"], x_ref, os.path.join(out_dir, "strokes.png"), title)


def evaluate(
    checkpoint: str, out_dir: str, machine: str | None = None, cycle: str | None = None
) -> dict[str, Any]:
    """``excavator-gym evaluate``: run the checkpoint, write the run directory; the record."""
    core, params, controller, meta = load_controller(checkpoint, machine, cycle)
    resolved = {"checkpoint": os.path.abspath(checkpoint), "machine": core.machine_name,
                "cycle": core.cycle_name}  # fmt: skip
    text = yaml.safe_dump(resolved, sort_keys=True)
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "config.resolved.yaml"), "w") as fh:
        fh.write(text)
    series = policy_episode(core, params, controller)
    record = episode_record(core, params, series, meta["algorithm"], int(meta["seed"]),
                            hashlib.sha256(text.encode()).hexdigest())  # fmt: skip
    write_evaluation(out_dir, core, params, series, record)
    return record
