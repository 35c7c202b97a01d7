"""A policy checkpoint run as a controller over a tracking cycle: ``excavator-gym evaluate``, and
the ``eval.json`` that training writes; and an oracle's schedule replayed the same way.

A deterministic full-cycle episode from step 0, randomisation off, through the env's own step
(:func:`excavator_env.envs.episode.run_episode`), recorded as ``simulate`` records a run:
``result.json`` (schema ``excavator-gym/result/v1``, ``kind: learned``, with the return and
whether the episode terminated) and ``timeseries.csv``. :func:`run_in_env` runs the shipped
checkpoints of the benchmark's learned strategies the same way, and replays the oracles' shipped
schedules (:mod:`baselines.oracle`), a channel's learned runs and oracle runs in one batch.
"""

from __future__ import annotations

import hashlib
import json
import os
from functools import partial
from typing import Any

import equinox as eqx
import jax
import numpy as np
import yaml
from jax import numpy as jnp
from safetensors import SafetensorError

from baselines import STRATEGIES
from baselines.learned import checkpoint_dir
from baselines.oracle import SCHEDULE_KNOTS, check_conditions, load_oracle, schedule_table
from baselines.oracle import controller as schedule_controller
from controllers import policy
from excavator_env.cycles import get_cycle
from excavator_env.energy import LEDGER_KEYS, shares
from excavator_env.envs.core import (
    OBS_SIZE,
    EnvParams,
    Excavator,
    default_params,
    held,
    with_references,
)
from excavator_env.envs.episode import run_episode
from excavator_env.fingerprint import code_fingerprint
from experiments.batch import stack
from experiments.config import RunConfig
from experiments.plots import plot_power_distribution, plot_strokes
from experiments.simulate import (
    RESULT_SCHEMA,
    Run,
    build_machine,
    operator_params,
    series_rows,
    tracking_of,
    versions,
    write_csv,
)  # fmt: skip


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
    checkpoint: str,
    machine: str | None = None,
    cycle: str | None = None,
    step_sizes: tuple[float, float] | None = None,
) -> tuple[Excavator, EnvParams, policy.PolicyParams, dict[str, Any]]:
    """The env a checkpoint drives (its own, or another ``machine`` / ``cycle`` / ``step_sizes``
    ``(control_dt, sim_dt)`` [s]), its params with the checkpoint's reward, and the controller;
    a mismatch, including a checkpoint made on another plant's code (:func:`check_plant_code`),
    is refused with its fields named."""
    try:
        controller, meta = policy.load(checkpoint)
    except json.JSONDecodeError as err:
        raise ValueError(f"checkpoint {checkpoint}: corrupt {policy.METADATA_FILE}: {err}") from err
    except SafetensorError as err:
        raise ValueError(f"checkpoint {checkpoint}: corrupt {policy.WEIGHTS_FILE}: {err}") from err
    control_dt, sim_dt = step_sizes or (meta["control_dt"], meta["sim_dt"])
    core = Excavator.make(machine or meta["machine"], meta["circuit"], cycle or meta["cycle"],
                          meta["action_mode"], control_dt, sim_dt)  # fmt: skip
    params = default_params(core, meta.get("reward"))
    policy.check_matches(meta, core, params.machine)
    check_plant_code(meta, checkpoint)
    return core, params, controller, meta


def check_plant_code(meta: dict[str, Any], checkpoint: str) -> None:
    """A ValueError if the checkpoint's ``code_fingerprint`` is missing or not the plant code's
    now (:func:`excavator_env.fingerprint.code_fingerprint`): its recorded evaluation no longer
    holds, and a policy trained on one plant is not a result on another."""
    made_on, now = meta.get("code_fingerprint"), code_fingerprint()
    if made_on != now:
        raise ValueError(
            f"checkpoint {checkpoint}: code_fingerprint: made on plant code {made_on!r}, the plant "
            f"is {now!r}; retrain it (shipped ones: python experiments/retrain_shipped.py)"
        )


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


def load_shipped(
    strategy: str, machine: str, cycle: str, step_sizes: tuple[float, float],
    directory: str | None = None,
) -> tuple[Excavator, EnvParams, policy.PolicyParams, dict[str, Any]]:  # fmt: skip
    """:func:`load_controller` of a learned strategy's shipped checkpoint (or the one in
    ``directory``) on ``machine`` and ``cycle``, refused by name unless it drives the strategy's
    circuit in its action mode."""
    directory = directory or str(checkpoint_dir(strategy, machine))
    core, params, controller, meta = load_controller(directory, machine, cycle, step_sizes)
    wanted = STRATEGIES[strategy]
    for key, value in (("circuit", wanted.circuit), ("action_mode", wanted.action_mode)):
        if meta[key] != value:
            raise ValueError(f"checkpoint {directory}: {key}: checkpoint {meta[key]!r}, strategy "
                             f"{strategy!r} {value!r}")  # fmt: skip
    return core, params, controller, meta


def _padded(params: EnvParams, n_steps: int) -> EnvParams:
    """``params`` with its references held at their last row to ``n_steps`` rows: the episode
    is unchanged (it reads no further than ``cycle_steps``)."""
    return with_references(params, held(params.x_ref, n_steps), held(params.v_ref, n_steps),
                           params.cycle_steps)  # fmt: skip


def _stacked(params: list[EnvParams]) -> EnvParams:
    """One batch (leading axis) of ``params`` (:func:`experiments.batch.stack`: any machines),
    their references padded to the longest."""
    n_max = max(p.x_ref.shape[0] for p in params)
    return stack([_padded(p, n_max) for p in params])


def _env_params(config: RunConfig, params: EnvParams) -> EnvParams:
    """``params`` with the config's operator gains."""
    return eqx.tree_at(lambda p: p.operator, params, operator_params(config, params.machine))


def _runs(configs: list[RunConfig], episodes: dict[str, Any]) -> list[Run]:
    """The :class:`Run` of each config of a batch of episodes (leading axis, config order)."""
    runs = []
    for k, config in enumerate(configs):
        series = host_series(jax.tree.map(lambda leaf, k=k: leaf[k], episodes))
        cycle = get_cycle(config.cycle, build_machine(config), config.integrator.control_dt)
        runs.append(_episode_run(config, cycle, series))
    return runs


def _learned(config: RunConfig) -> tuple[Excavator, EnvParams, policy.PolicyParams]:
    """A learned strategy's shipped checkpoint on the config's machine and cycle: its env, its
    params with the config's operator gains and the controller."""
    core, params, controller, _ = load_shipped(
        config.strategy, config.machine.name, config.cycle,
        (config.integrator.control_dt, config.integrator.sim_dt),
    )  # fmt: skip
    return core, _env_params(config, params), controller


def _scheduled(config: RunConfig) -> tuple[Excavator, EnvParams, jax.Array]:
    """An oracle's shipped schedule on the config's machine and cycle, refused under other
    conditions than its search's: its env, params and table (n_steps, channels)."""
    strategy = STRATEGIES[config.strategy]
    check_conditions(config.integrator.control_dt, config.integrator.sim_dt,
                     config.operator.model_dump())  # fmt: skip
    core = Excavator.make(config.machine.name, strategy.circuit, config.cycle,
                          strategy.action_mode, control_dt=config.integrator.control_dt,
                          sim_dt=config.integrator.sim_dt)  # fmt: skip
    params = _env_params(config, core.default_params)
    entry = load_oracle(config.strategy, config.machine.name, config.cycle)
    table = schedule_table(strategy.action_mode, params.x_ref.shape[0], jnp.asarray(entry["knots"]))
    return core, params, table


def _zero_policy(core: Excavator) -> policy.PolicyParams:
    """A one-layer policy of zeros: the placeholder of a batch that holds no learned run."""
    return policy.PolicyParams(
        weights=(jnp.zeros((OBS_SIZE, core.action_size)),), biases=(jnp.zeros(core.action_size),),
        obs_mean=jnp.zeros(OBS_SIZE), obs_var=jnp.ones(OBS_SIZE), activation="tanh",
        output="clip", obs_clip=1.0, obs_epsilon=1.0,
    )  # fmt: skip


@partial(jax.jit, static_argnums=0)
def _env_episodes(
    core: Excavator, params: EnvParams, controllers: policy.PolicyParams, tables: jax.Array,
    scheduled: jax.Array,
) -> dict[str, Any]:  # fmt: skip
    """The env's episode of each run of a batch (leading axis) under its policy or, where
    ``scheduled``, its schedule table (:func:`baselines.oracle.controller`): both are evaluated
    and one applied, so a learned strategy and its channel's oracle share one program."""

    def one(p: EnvParams, controller: policy.PolicyParams, table: jax.Array, use_table: jax.Array):
        follow, step0 = schedule_controller(core, table)

        def act(step: jax.Array, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
            from_table, step = follow(step, obs)
            from_policy, _ = policy.update(controller, None, obs)
            return jnp.where(use_table, from_table, from_policy), step

        return run_episode(core, p, jax.random.PRNGKey(0), act, step0)

    return jax.vmap(one)(params, controllers, tables, scheduled)


def run_in_env(configs: list[RunConfig]) -> list[Run]:
    """Learned strategies' and oracles' runs of one circuit and action mode in the env's own
    compiled loop, from the cycle's start with randomisation off and each config's operator
    gains, all in one vmapped program (:func:`_env_episodes`): a learned strategy's shipped
    checkpoint on the observation it was trained on, an oracle's shipped schedule
    (:mod:`baselines.oracle`)."""
    modes = {(STRATEGIES[c.strategy].circuit, STRATEGIES[c.strategy].action_mode) for c in configs}
    if len(modes) != 1:
        raise ValueError(f"run_in_env: one circuit and action mode per batch, not {sorted(modes)}")
    scheduled = [STRATEGIES[c.strategy].kind == "oracle" for c in configs]
    loaded = [_scheduled(c) if s else _learned(c) for c, s in zip(configs, scheduled, strict=True)]
    core = loaded[-1][0]  # the machine and the cycle are in the params
    n_max = max(params.x_ref.shape[0] for _, params, _ in loaded)
    policies = [c for (_, _, c), s in zip(loaded, scheduled, strict=True) if not s]
    placeholder = policies[0] if policies else _zero_policy(core)  # its actions are not applied
    blank = jnp.zeros((n_max, len(SCHEDULE_KNOTS[core.action_mode])), jnp.float32)
    controllers, tables = [], []
    for (_, _, c), s in zip(loaded, scheduled, strict=True):
        controllers.append(placeholder if s else c)
        tables.append(held(c, n_max) if s else blank)
    batch = _stacked([params for _, params, _ in loaded])
    tables, scheduled = jnp.stack(tables), jnp.asarray(scheduled)
    episodes = _env_episodes(core, batch, stack(controllers), tables, scheduled)
    return _runs(configs, episodes)


def _episode_run(config: RunConfig, cycle: Any, series: dict[str, Any]) -> Run:
    """A :class:`Run` of an env episode's host series; the ledger its steps' float64 sums."""
    ledger = {k: float(np.sum(series[f"energy_{k}"], dtype=np.float64)) for k in LEDGER_KEYS}
    return Run(config, cycle, ledger, series)
