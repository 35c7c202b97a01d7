"""``excavator-gym train``: a typed config in; a run directory out.

``DIR/config.resolved.yaml``, ``DIR/manifest.json`` (versions, git commit, the config's
SHA-256), TensorBoard events under ``DIR/tb/`` (losses, episode return, and each evaluation's
input energy, shares and tracking), the checkpoint ``DIR/checkpoint/`` (:mod:`controllers.policy`)
and ``DIR/eval.json``: the deterministic full-cycle episode of the final policy
(:mod:`experiments.evaluate`); ``DIR/best/``, the evaluated checkpoint of least input within the
tracking budget, with its ``eval.json``; ``DIR/progress.json``, the iterations and steps done
and the wall time [s] so far (compile, warm start and evaluations included; jax_ppo).
``resume=True`` continues from the run's last saved state. ``algorithm.imitate`` (jax_ppo)
first fits the agent to a teacher law (:mod:`experiments.trainers.imitation`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import time
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import yaml
from tqdm import tqdm

from baselines.tuned import within_budget
from controllers import policy
from excavator_env.energy import SHARE_KEYS
from excavator_env.envs.core import EnvParams, Excavator, default_params, randomisation_params
from excavator_env.envs.motions import per_env_references, random_motions, reference_axes
from excavator_env.fingerprint import code_fingerprint
from experiments.evaluate import episode_record, policy_episode
from experiments.simulate import versions
from experiments.train_config import TrainConfig

CHECKPOINT_DIR = "checkpoint"
BEST_DIR = "best"  # the evaluated checkpoint of least input within the tracking budget
TRAIN_STATE = "train_state.eqx"
PROGRESS = "progress.json"
MANIFEST_SCHEMA = "excavator-gym/train-manifest/v1"


class TensorBoard:
    """Scalars to TensorBoard event files with tensorboard's own writer (no torch, no TF)."""

    def __init__(self, logdir: str) -> None:
        from tensorboard.summary.writer.event_file_writer import EventFileWriter

        self._writer = EventFileWriter(logdir)

    def scalars(self, values: dict[str, float], step: int) -> None:
        from tensorboard.compat.proto.event_pb2 import Event
        from tensorboard.compat.proto.summary_pb2 import Summary

        summary = Summary(value=[Summary.Value(tag=k, simple_value=float(v))
                                 for k, v in values.items()])  # fmt: skip
        self._writer.add_event(Event(wall_time=time.time(), step=int(step), summary=summary))
        self._writer.flush()

    def close(self) -> None:
        self._writer.close()


def env_and_params(config: TrainConfig) -> tuple[Excavator, EnvParams, EnvParams]:
    """The env, its training params (the config's randomisation) and its evaluation params
    (randomisation off: the cycle as designed, from step 0)."""
    e = config.env
    core = Excavator.make(e.machine, e.circuit, e.cycle, e.action_mode,
                          e.integrator.control_dt, e.integrator.sim_dt)  # fmt: skip
    evaluation = default_params(core, e.reward.model_dump())
    randomisation = randomisation_params(
        e.randomisation.model_dump(), evaluation.machine, int(evaluation.cycle_steps)
    )
    training = eqx.tree_at(lambda p: p.randomisation, evaluation, randomisation)
    return core, training, evaluation


def batch_params(
    config: TrainConfig, core: Excavator, training: EnvParams
) -> tuple[EnvParams, Any]:
    """The training envs' params and their ``vmap`` axes (None: shared by every env); with
    ``env.motions.share`` > 0 a share of the envs follows random motions
    (:mod:`excavator_env.envs.motions`), each env its own references."""
    m = config.env.motions
    if m.share == 0.0:
        return training, None
    x_ref, v_ref = random_motions(
        training.machine, core.control_dt, np.asarray(training.x_ref[0]),
        np.asarray(training.theta_guess), int(training.cycle_steps), m.count, m.pace_max,
        m.move_probability, m.seed,
    )  # fmt: skip
    batched = per_env_references(training, x_ref, v_ref, m.share, config.train.num_envs)
    return batched, reference_axes(batched)


def checkpoint_metadata(config: TrainConfig, core: Excavator, params: EnvParams, steps: int):
    """What the checkpoint says of its env and training."""
    return {
        **policy.env_metadata(core, params.machine), "algorithm": config.algorithm.name,
        "seed": config.train.seed, "trained_steps": int(steps),
        "reward": config.env.reward.model_dump(), "code_fingerprint": code_fingerprint(),
    }  # fmt: skip


def evaluation_scalars(record: dict[str, Any]) -> dict[str, float]:
    """An evaluation's TensorBoard scalars."""
    values = {"eval/input_J": record["energy_J"]["input"], "eval/return": record["episode_return"],
              "eval/terminated": float(record["terminated"]),
              "eval/tracking_rms_share": record["tracking"]["rms_share_of_stroke"],
              "eval/tracking_max_share": record["tracking"]["max_share_of_stroke"]}  # fmt: skip
    values |= {f"eval/share_{k}": record["share_of_input"][k] for k in SHARE_KEYS}
    return values


def evaluate_checkpoint(
    config: TrainConfig, directory: str, core: Excavator, params: EnvParams, sha: str
) -> dict[str, Any]:
    """The record of the checkpoint in ``directory`` as saved (read back, as ``evaluate`` reads
    it): the same compiled episode, so ``evaluate`` reproduces it."""
    controller, _ = policy.load(directory)
    series = policy_episode(core, params, controller)
    return episode_record(core, params, series, config.algorithm.name, config.train.seed, sha)


def save_and_evaluate(
    config: TrainConfig,
    out_dir: str,
    env: tuple[Excavator, EnvParams],
    sha: str,
    params: policy.PolicyParams,
    steps: int,
) -> dict[str, Any]:
    """Save the policy as the run's checkpoint after ``steps`` env steps; return its evaluation
    record (every trainer's per-period save and evaluation)."""
    core, evaluation = env
    directory = os.path.join(out_dir, CHECKPOINT_DIR)
    policy.save(directory, params, checkpoint_metadata(config, core, evaluation, steps))
    return evaluate_checkpoint(config, directory, core, evaluation, sha)


def keep_if_best(out_dir: str, record: dict[str, Any]) -> bool:
    """Copy the run's checkpoint and its evaluation to ``DIR/best/`` if it is the one of least
    input so far among those that complete the cycle within the tracking budget
    (:data:`baselines.tuned.TRACKING_BUDGET`): what the benchmark compares at. True if kept."""
    if record["terminated"] or not within_budget(record["tracking"]):
        return False
    best = os.path.join(out_dir, BEST_DIR)
    path = os.path.join(best, "eval.json")
    if os.path.isfile(path):
        with open(path) as fh:
            if json.load(fh)["energy_J"]["input"] <= record["energy_J"]["input"]:
                return False
    shutil.copytree(os.path.join(out_dir, CHECKPOINT_DIR), best, dirs_exist_ok=True)
    with open(path, "w") as fh:
        json.dump(record, fh, indent=2)
    return True


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             cwd=os.path.dirname(__file__), check=True)  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip() or None


def _library_versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    found = {}
    for name in ("equinox", "optax", "gymnasium", "stable-baselines3", "torch", "rl_zoo3"):
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            continue
    return found


def resolved_text(config: TrainConfig) -> str:
    """``config.resolved.yaml``: every field of the config, defaults included, keys sorted."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=True)


def prepare(config: TrainConfig, out_dir: str) -> str:
    """Write ``config.resolved.yaml`` and ``manifest.json``; return the config's SHA-256."""
    os.makedirs(out_dir, exist_ok=True)
    text = resolved_text(config)
    with open(os.path.join(out_dir, "config.resolved.yaml"), "w") as fh:
        fh.write(text)
    sha = hashlib.sha256(text.encode()).hexdigest()
    manifest = {"schema": MANIFEST_SCHEMA, "config_sha256": sha, "git_commit": _git_commit(),
                "versions": {**versions(), **_library_versions()}}  # fmt: skip
    with open(os.path.join(out_dir, "manifest.json"), "w") as fh:
        json.dump(manifest, fh, indent=2)
    return sha


def load_run_config(out_dir: str) -> TrainConfig:
    """The config of an earlier run directory (for ``--resume``)."""
    path = os.path.join(out_dir, "config.resolved.yaml")
    if not os.path.isfile(path):
        raise ValueError(f"--resume {out_dir}: no config.resolved.yaml; not a training run")
    with open(path) as fh:
        return TrainConfig.model_validate(yaml.safe_load(fh))


def train(
    config: TrainConfig,
    out_dir: str,
    resume: bool = False,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Train as configured into ``out_dir``; returns the ``eval.json`` record.
    ``on_evaluation`` gets every evaluation's record as training goes (a sweep's trial reports
    them to Ray Tune, whose schedulers may stop it there)."""
    sha = prepare(config, out_dir)
    if config.algorithm.name == "jax_ppo":
        record = _train_jax_ppo(config, out_dir, sha, resume, on_evaluation)
    else:
        from experiments.trainers.sb3 import train_sb3

        record = train_sb3(config, out_dir, sha, resume, on_evaluation)
    with open(os.path.join(out_dir, "eval.json"), "w") as fh:
        json.dump(record, fh, indent=2)
    return record


def _train_jax_ppo(
    config: TrainConfig, out_dir: str, sha: str, resume: bool,
    on_evaluation: Callable[[dict[str, Any]], None] | None,
) -> dict[str, Any]:  # fmt: skip
    return _jax_ppo_seeds([config], [out_dir], [sha], resume, [on_evaluation])[0]


def same_but_seed(configs: list[TrainConfig]) -> bool:
    """Whether ``configs`` are ``jax_ppo`` runs that differ in ``train.seed`` alone: what
    :func:`train_seeds` runs as one program."""

    def unseeded(c: TrainConfig) -> dict:
        return c.model_copy(update={"train": c.train.model_copy(update={"seed": 0})}).model_dump()

    first = configs[0]
    return first.algorithm.name == "jax_ppo" and all(unseeded(c) == unseeded(first)
                                                     for c in configs)  # fmt: skip


def train_seeds(
    configs: list[TrainConfig],
    out_dirs: list[str],
    on_evaluation: list[Callable[[dict[str, Any]], None] | None] | None = None,
) -> list[dict[str, Any]]:
    """``jax_ppo`` runs that differ only in ``train.seed`` as one program (the trainer's seed
    axis): each seed writes its own run directory, as :func:`train` would alone, and trains as
    it would alone up to XLA's batching of the same sums (tests/test_jax_ppo.py)."""
    if not same_but_seed(configs):
        raise ValueError("train_seeds: the configs must be jax_ppo runs differing in train.seed")
    shas = [prepare(config, out_dir) for config, out_dir in zip(configs, out_dirs, strict=True)]
    callbacks = on_evaluation or [None] * len(configs)
    records = _jax_ppo_seeds(configs, out_dirs, shas, False, callbacks)
    for out_dir, record in zip(out_dirs, records, strict=True):
        with open(os.path.join(out_dir, "eval.json"), "w") as fh:
            json.dump(record, fh, indent=2)
    return records


def _seed_state(state: Any, seed: int, n_envs: int) -> Any:
    """Seed ``seed``'s slice of a seed-batched training state: the state it would have alone
    (per-seed leaves keep a seed axis of 1; the envs are ``n_envs`` per seed, flat)."""
    envs = slice(seed * n_envs, (seed + 1) * n_envs)
    one = slice(seed, seed + 1)
    return state._replace(
        agent=jax.tree.map(lambda x: x[one], state.agent),
        opt_state=jax.tree.map(lambda x: x[one], state.opt_state),
        stats=jax.tree.map(lambda x: x[one], state.stats),
        env=jax.tree.map(lambda x: x[envs], state.env), obs=state.obs[envs],
        episode_return=state.episode_return[envs], key=state.key[one],
    )  # fmt: skip


def _jax_ppo_seeds(
    configs: list[TrainConfig], out_dirs: list[str], shas: list[str], resume: bool,
    callbacks: list[Callable[[dict[str, Any]], None] | None],
) -> list[dict[str, Any]]:  # fmt: skip
    from experiments.trainers.jax_ppo import PPOSettings, make_trainer, policy_params

    started = time.perf_counter()
    config, n_seeds = configs[0], len(configs)
    core, training, evaluation = env_and_params(config)
    hp = config.algorithm.model_dump(exclude={"name", "imitate"})
    settings = PPOSettings(num_envs=config.train.num_envs, **{**hp, "hidden": tuple(hp["hidden"])})
    per_iteration = settings.steps_per_iteration
    needed = math.ceil(config.train.total_steps / per_iteration)  # whole iterations, rounded up
    iterations = max(1, min(round(config.train.eval_every / per_iteration), needed))
    batched, axes = batch_params(config, core, training)
    if axes is not None and n_seeds > 1:  # every seed's envs follow the same motions
        batched = jax.tree.map(lambda ax, x: x if ax is None else jnp.concatenate([x] * n_seeds),
                               axes, batched, is_leaf=lambda ax: ax is None)  # fmt: skip
    trainer = make_trainer(core, batched, settings, n_seeds, iterations, axes)
    state = trainer.init(jnp.asarray([c.train.seed for c in configs], jnp.uint32))
    done, earlier_wall = 0, 0.0  # iterations; [s] of the runs this one resumes
    if resume:  # a single run (train --resume)
        state = eqx.tree_deserialise_leaves(os.path.join(out_dirs[0], TRAIN_STATE), state)
        with open(os.path.join(out_dirs[0], PROGRESS)) as fh:
            progress = json.load(fh)
        # None: resumed from a run that predates wall-time recording, whose time is unknown
        done, earlier_wall = progress["iterations"], progress.get("wall_s")
    boards = [TensorBoard(os.path.join(out_dir, "tb")) for out_dir in out_dirs]
    imitate = config.algorithm.imitate
    if imitate is not None and not resume:
        from experiments.trainers.imitation import warm_start

        fitted = []
        for seed, board in enumerate(boards):  # each seed's warm start as it would be alone
            alone = _seed_state(state, seed, settings.num_envs)
            one, losses = warm_start(core, training, settings, alone, imitate.teacher,
                                     imitate.num_envs, imitate.n_steps, imitate.epochs,
                                     imitate.dagger_rounds)  # fmt: skip
            fitted.append(one)
            board.scalars({f"imitate/{k}": v for k, v in losses.items()}, 0)

        def stacked(field: str) -> Any:
            return jax.tree.map(
                lambda *xs: jnp.concatenate(xs), *(getattr(f, field) for f in fitted)
            )

        state = state._replace(agent=stacked("agent"), opt_state=stacked("opt_state"),
                               stats=stacked("stats"))  # fmt: skip
    # whole periods: the last may run past total_steps by less than one period
    periods = math.ceil(max(needed - done, 0) / iterations)
    bar = tqdm(total=(done + periods * iterations) * per_iteration * n_seeds,
               initial=done * per_iteration * n_seeds, unit="step", unit_scale=True,
               desc="jax_ppo")  # fmt: skip
    records: list[dict[str, Any] | None] = [None] * n_seeds
    for _ in range(periods):
        state, metrics = trainer.period(state)
        metrics = jax.device_get(metrics)
        done += iterations
        steps = done * per_iteration
        for seed, (cfg, out_dir, board) in enumerate(zip(configs, out_dirs, boards, strict=True)):
            for i in range(iterations):
                values = {f"train/{k}": float(np.asarray(v)[i, seed]) for k, v in metrics.items()
                          if k != "episodes"}  # fmt: skip
                if metrics["episodes"][i, seed] == 0:
                    del values["train/episode_return"]  # no episode ended in this iteration
                board.scalars(values, (done - iterations + i + 1) * per_iteration)
            alone = _seed_state(state, seed, settings.num_envs)
            agent = jax.tree.map(lambda x: x[0], alone.agent)
            stats = jax.tree.map(lambda x: x[0], alone.stats)
            record = save_and_evaluate(cfg, out_dir, (core, evaluation), shas[seed],
                                       policy_params(settings, agent, stats), steps)  # fmt: skip
            eqx.tree_serialise_leaves(os.path.join(out_dir, TRAIN_STATE), alone)
            wall = None if earlier_wall is None else earlier_wall + time.perf_counter() - started
            with open(os.path.join(out_dir, PROGRESS), "w") as fh:
                json.dump({"iterations": done, "steps": steps, "wall_s": wall}, fh)
            kept = keep_if_best(out_dir, record)
            board.scalars({**evaluation_scalars(record), "eval/kept_as_best": float(kept)}, steps)
            if callbacks[seed] is not None:
                callbacks[seed](record)
            records[seed] = record
        bar.update(iterations * per_iteration * n_seeds)
    bar.close()
    for board in boards:
        board.close()
    for seed, record in enumerate(records):
        if record is None:  # resumed a finished run: evaluate what it saved
            directory = os.path.join(out_dirs[seed], CHECKPOINT_DIR)
            records[seed] = evaluate_checkpoint(configs[seed], directory, core, evaluation,
                                                shas[seed])  # fmt: skip
    return records
