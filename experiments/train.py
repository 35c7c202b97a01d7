"""``excavator-gym train``: a typed config in; a run directory out.

``DIR/config.resolved.yaml``, ``DIR/manifest.json`` (versions, git commit, the config's
SHA-256), TensorBoard events under ``DIR/tb/`` (losses, episode return, and each evaluation's
input energy, shares and tracking), the checkpoint ``DIR/checkpoint/`` (:mod:`controllers.policy`)
and ``DIR/eval.json``: the deterministic full-cycle episode of the final policy
(:mod:`experiments.evaluate`); ``DIR/best/``, the evaluated checkpoint of least input within the
tracking budget, with its ``eval.json``. ``resume=True`` continues from the run's last saved
state. ``algorithm.imitate`` (jax_ppo) first fits the agent to a teacher law
(:mod:`experiments.trainers.imitation`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import time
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


def prepare(config: TrainConfig, out_dir: str) -> str:
    """Write ``config.resolved.yaml`` and ``manifest.json``; return the config's SHA-256."""
    os.makedirs(out_dir, exist_ok=True)
    text = yaml.safe_dump(config.model_dump(mode="json"), sort_keys=True)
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


def train(config: TrainConfig, out_dir: str, resume: bool = False) -> dict[str, Any]:
    """Train as configured into ``out_dir``; returns the ``eval.json`` record."""
    sha = prepare(config, out_dir)
    if config.algorithm.name == "jax_ppo":
        record = _train_jax_ppo(config, out_dir, sha, resume)
    else:
        from experiments.trainers.sb3 import train_sb3

        record = train_sb3(config, out_dir, sha, resume)
    with open(os.path.join(out_dir, "eval.json"), "w") as fh:
        json.dump(record, fh, indent=2)
    return record


def _train_jax_ppo(config: TrainConfig, out_dir: str, sha: str, resume: bool) -> dict[str, Any]:
    from experiments.trainers.jax_ppo import PPOSettings, make_trainer, policy_params

    core, training, evaluation = env_and_params(config)
    hp = config.algorithm.model_dump(exclude={"name", "imitate"})
    settings = PPOSettings(num_envs=config.train.num_envs, **{**hp, "hidden": tuple(hp["hidden"])})
    per_iteration = settings.steps_per_iteration
    needed = math.ceil(config.train.total_steps / per_iteration)  # whole iterations, rounded up
    iterations = max(1, min(round(config.train.eval_every / per_iteration), needed))
    batched, axes = batch_params(config, core, training)
    trainer = make_trainer(core, batched, settings, 1, iterations, axes)
    state = trainer.init(jnp.asarray([config.train.seed], jnp.uint32))
    done = 0  # iterations
    if resume:
        state = eqx.tree_deserialise_leaves(os.path.join(out_dir, TRAIN_STATE), state)
        with open(os.path.join(out_dir, PROGRESS)) as fh:
            done = json.load(fh)["iterations"]
    board = TensorBoard(os.path.join(out_dir, "tb"))
    imitate = config.algorithm.imitate
    if imitate is not None and not resume:
        from experiments.trainers.imitation import warm_start

        state, losses = warm_start(core, training, settings, state, imitate.teacher,
                                   imitate.num_envs, imitate.n_steps, imitate.epochs)  # fmt: skip
        board.scalars({f"imitate/{k}": v for k, v in losses.items()}, 0)
    # whole periods: the last may run past total_steps by less than one period
    periods = math.ceil(max(needed - done, 0) / iterations)
    bar = tqdm(total=(done + periods * iterations) * per_iteration, initial=done * per_iteration,
               unit="step", unit_scale=True, desc="jax_ppo")  # fmt: skip
    record = None
    for _ in range(periods):
        state, metrics = trainer.period(state)
        metrics = jax.device_get(metrics)
        for i in range(iterations):
            step = (done + i + 1) * per_iteration
            values = {f"train/{k}": float(np.asarray(v)[i, 0]) for k, v in metrics.items()
                      if k != "episodes"}  # fmt: skip
            if metrics["episodes"][i, 0] == 0:
                del values["train/episode_return"]  # no episode ended in this iteration
            board.scalars(values, step)
        done += iterations
        steps = done * per_iteration
        agent = jax.tree.map(lambda x: x[0], state.agent)
        stats = jax.tree.map(lambda x: x[0], state.stats)
        record = save_and_evaluate(config, out_dir, (core, evaluation), sha,
                                   policy_params(settings, agent, stats), steps)  # fmt: skip
        eqx.tree_serialise_leaves(os.path.join(out_dir, TRAIN_STATE), state)
        with open(os.path.join(out_dir, PROGRESS), "w") as fh:
            json.dump({"iterations": done, "steps": steps}, fh)
        kept = keep_if_best(out_dir, record)
        board.scalars({**evaluation_scalars(record), "eval/kept_as_best": float(kept)}, steps)
        bar.update(iterations * per_iteration)
    bar.close()
    board.close()
    if record is None:  # resumed a finished run: evaluate what it saved
        record = evaluate_checkpoint(config, os.path.join(out_dir, CHECKPOINT_DIR), core,
                                     evaluation, sha)  # fmt: skip
    return record
