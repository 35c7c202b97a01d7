"""Regenerate the shipped artefacts that rest on the plant: the tuned constants, the oracles and
the learned policies (issue 14 item 7). Run it after any change to the plant, the operator or
the default ``sim_dt`` (the plant's code fingerprint,
:func:`excavator_env.fingerprint.code_fingerprint`, changes; the re-evaluation tests then name
every artefact made on the old plant).

    python experiments/retrain_shipped.py          # the constants, the oracles, every policy
    python experiments/retrain_shipped.py --only learned_pump/jcb_micro --skip-tuned --skip-oracles
    python experiments/retrain_shipped.py --only learned_pump/jcb_micro --from-run runs/DIR

Each policy trains from its config ``experiments/configs/train/learned/<strategy>_<machine>.yaml``
into ``runs/retrain/<strategy>_<machine>/`` (``excavator-gym train``); what ships, in
``baselines/policies/<strategy>/<machine>/``, is that run's ``best/`` checkpoint (least input on
the training cycle within the tracking budget), its ``eval.json``, the resolved config and
``training.json`` (wall time, steps, the plant fingerprint, the machine it ran on).
``--from-run`` ships a run already made with ``excavator-gym train --config`` on that config
(checked: the resolved config byte for byte, the plant, the steps). The tuned
constants are rerun by ``experiments/tune_constants.py`` and the oracles, which start from
them, by ``experiments/oracles.py`` (``baselines/oracles.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from baselines import LEARNED
from baselines.learned import CONFIG_FILE, EVALUATION_FILE, checkpoint_dir, train_config_path
from baselines.oracle import ORACLE_FILE
from baselines.tuned import TUNED_FILE
from controllers.policy import METADATA_FILE, WEIGHTS_FILE
from excavator_env.fingerprint import code_fingerprint
from excavator_env.params import MACHINES
from experiments.config import load_config
from experiments.train import BEST_DIR, PROGRESS, resolved_text, train
from experiments.train_config import TrainConfig

TRAINING_FILE = "training.json"
SHIPPED_FILES = (WEIGHTS_FILE, METADATA_FILE, EVALUATION_FILE, CONFIG_FILE, TRAINING_FILE)
MAX_SHIPPED_BYTES = 1_000_000  # [B] issue 14: each shipped file under 1 MB


def train_policy(strategy: str, machine: str, work_dir: Path) -> Path:
    """Train one shipped policy from its config into ``work_dir/<strategy>_<machine>``."""
    out = work_dir / f"{strategy}_{machine}"
    shutil.rmtree(out, ignore_errors=True)
    train(shipped_config(strategy, machine), str(out))
    return out


def shipped_config(strategy: str, machine: str) -> TrainConfig:
    """The training config a shipped policy is made from, as ``train --config`` reads it."""
    return load_config(str(train_config_path(strategy, machine)), [], TrainConfig)


def ship(strategy: str, machine: str, run: Path, target: Path | None = None) -> dict:
    """Copy a finished training run's ``best/`` checkpoint into the package (or ``target``);
    returns the training summary written beside it. The run must be one of this policy's
    shipped config on this plant, run to its end: an error names what differs."""
    config = shipped_config(strategy, machine)
    if not (run / CONFIG_FILE).is_file():
        raise ValueError(f"{run}: no {CONFIG_FILE}; not a training run")
    resolved = (run / CONFIG_FILE).read_text()
    if resolved != resolved_text(config):
        differ = _differing_keys(yaml.safe_load(resolved), config.model_dump(mode="json"))
        differ = differ or ["its text alone"]
        source = train_config_path(strategy, machine)
        raise ValueError(f"{run}: trained from another config than {source}; differs at {differ}")
    best = run / BEST_DIR
    if not (best / EVALUATION_FILE).is_file():
        raise RuntimeError(f"{strategy}/{machine}: no evaluation completed the cycle within the "
                           f"tracking budget; nothing to ship (see {run}/tb)")  # fmt: skip
    meta = json.loads((best / METADATA_FILE).read_text())
    made, now = meta["code_fingerprint"], code_fingerprint()
    if made != now:
        raise ValueError(
            f"{run}: code_fingerprint: made on plant code {made!r}, the plant is {now!r}"
        )
    if not (run / PROGRESS).is_file():
        raise ValueError(f"{run}: no {PROGRESS}; not a jax_ppo training run")
    progress = json.loads((run / PROGRESS).read_text())
    if progress["steps"] < config.train.total_steps:
        raise ValueError(f"{run}: stopped at {progress['steps']} steps of total_steps "
                         f"{config.train.total_steps}; resume it or train again")  # fmt: skip
    if progress.get("wall_s") is None:
        raise ValueError(f"{run}: {PROGRESS} has no wall_s (older than its recording, or "
                         "resumed from such a run): its training time is unknown")  # fmt: skip
    target = checkpoint_dir(strategy, machine) if target is None else target
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    for name in (WEIGHTS_FILE, METADATA_FILE, EVALUATION_FILE):
        shutil.copy(best / name, target / name)
    shutil.copy(run / CONFIG_FILE, target / CONFIG_FILE)
    summary = {
        "strategy": strategy, "machine": machine, "wall_s": round(progress["wall_s"], 1),
        "total_steps": config.train.total_steps, "kept_steps": meta["trained_steps"],
        "code_fingerprint": meta["code_fingerprint"], "cpu": cpu_name(), "cores": os.cpu_count(),
        "what": "excavator-gym train wall time: compile, warm start, training and every "
        "evaluation",
    }  # fmt: skip
    (target / TRAINING_FILE).write_text(json.dumps(summary, indent=2) + "\n")
    for name in SHIPPED_FILES:
        size = (target / name).stat().st_size
        if size >= MAX_SHIPPED_BYTES:
            raise RuntimeError(f"{target / name}: {size} B, over {MAX_SHIPPED_BYTES}")
    return summary


def _differing_keys(ran: object, wanted: object, prefix: str = "") -> list[str]:
    """The dotted keys at which two resolved configs differ."""
    if isinstance(ran, dict) and isinstance(wanted, dict):
        keys = sorted(set(ran) | set(wanted))
        return [d for k in keys for d in _differing_keys(ran.get(k), wanted.get(k),
                                                            f"{prefix}{k}.")]  # fmt: skip
    return [] if ran == wanted else [prefix.rstrip(".")]


def cpu_name() -> str:
    """The CPU's model name (Linux's ``/proc/cpuinfo``), else what :mod:`platform` knows."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, metavar="STRATEGY/MACHINE",
                        help="retrain just these policies")  # fmt: skip
    parser.add_argument("--skip-tuned", action="store_true", help="leave the tuned constants")
    parser.add_argument("--skip-oracles", action="store_true", help="leave the oracles")
    parser.add_argument("--work-dir", default="runs/retrain", help="training run directories")
    parser.add_argument("--from-run", default=None, metavar="DIR",
                        help="ship this finished run of the one policy --only names: nothing is "
                        "trained, and the constants and oracles are left")  # fmt: skip
    args = parser.parse_args(argv)
    every = [f"{s}/{m}" for s in LEARNED for m in MACHINES]
    chosen = every if args.only is None else args.only
    for name in chosen:
        if name not in every:
            parser.error(f"--only: unknown {name!r}; known: {every}")
    if args.from_run is not None:
        if len(chosen) != 1:
            parser.error("--from-run: name its one policy with --only STRATEGY/MACHINE")
        print(json.dumps(ship(*chosen[0].split("/"), Path(args.from_run))), flush=True)
        return
    if not args.skip_tuned:
        subprocess.run([sys.executable, "experiments/tune_constants.py", "--out", str(TUNED_FILE)],
                       check=True, env={**os.environ, "PYTHONPATH": "."})  # fmt: skip
    if not args.skip_oracles:
        subprocess.run([sys.executable, "experiments/oracles.py", "--out", str(ORACLE_FILE)],
                       check=True, env={**os.environ, "PYTHONPATH": "."})  # fmt: skip
    for name in chosen:
        strategy, machine = name.split("/")
        run = train_policy(strategy, machine, Path(args.work_dir))
        print(json.dumps(ship(strategy, machine, run)), flush=True)


if __name__ == "__main__":
    main()
