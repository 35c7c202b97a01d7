"""Regenerate the shipped artefacts that rest on the plant: the tuned constants, the oracles and
the learned policies (issue 14 item 7). Run it after any change to the plant, the operator or
the default ``sim_dt`` (the plant's code fingerprint,
:func:`excavator_env.fingerprint.code_fingerprint`, changes; the re-evaluation tests then name
every artefact made on the old plant).

    python experiments/retrain_shipped.py          # the constants, the oracles, every policy
    python experiments/retrain_shipped.py --only learned_pump/jcb_micro --skip-tuned --skip-oracles

Each policy trains from its config ``experiments/configs/train/learned/<strategy>_<machine>.yaml``
into ``runs/retrain/<strategy>_<machine>/`` (``excavator-gym train``); what ships, in
``baselines/policies/<strategy>/<machine>/``, is that run's ``best/`` checkpoint (least input on
the training cycle within the tracking budget), its ``eval.json``, the resolved config and
``training.json`` (wall time, steps, the plant fingerprint, the machine it ran on). The tuned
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
import time
from pathlib import Path

import yaml

from baselines import LEARNED
from baselines.learned import CONFIG_FILE, EVALUATION_FILE, checkpoint_dir, train_config_path
from baselines.oracle import ORACLE_FILE
from baselines.tuned import TUNED_FILE
from controllers.policy import METADATA_FILE, WEIGHTS_FILE
from excavator_env.fingerprint import code_fingerprint
from excavator_env.params import MACHINES
from experiments.train import BEST_DIR, train
from experiments.train_config import TrainConfig

TRAINING_FILE = "training.json"
SHIPPED_FILES = (WEIGHTS_FILE, METADATA_FILE, EVALUATION_FILE, CONFIG_FILE, TRAINING_FILE)
MAX_SHIPPED_BYTES = 1_000_000  # [B] issue 14: each shipped file under 1 MB


def retrain_policy(strategy: str, machine: str, work_dir: Path) -> dict:
    """Train one shipped policy from its config and copy its best checkpoint into the package;
    returns the training summary. An error if no evaluation was within the budget."""
    with open(train_config_path(strategy, machine)) as fh:
        config = TrainConfig.model_validate(yaml.safe_load(fh))
    out = work_dir / f"{strategy}_{machine}"
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    train(config, str(out))
    wall = time.perf_counter() - start
    best = out / BEST_DIR
    if not (best / EVALUATION_FILE).is_file():
        raise RuntimeError(f"{strategy}/{machine}: no evaluation completed the cycle within the "
                           f"tracking budget; nothing to ship (see {out}/tb)")  # fmt: skip
    target = checkpoint_dir(strategy, machine)
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    for name in (WEIGHTS_FILE, METADATA_FILE, EVALUATION_FILE):
        shutil.copy(best / name, target / name)
    shutil.copy(out / CONFIG_FILE, target / CONFIG_FILE)
    summary = {
        "strategy": strategy, "machine": machine, "wall_s": round(wall, 1),
        "total_steps": config.train.total_steps,
        "kept_steps": json.loads((best / METADATA_FILE).read_text())["trained_steps"],
        "code_fingerprint": code_fingerprint(), "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(), "what": "excavator-gym train wall time: compile, warm start, "
        "training and every evaluation",
    }  # fmt: skip
    (target / TRAINING_FILE).write_text(json.dumps(summary, indent=2) + "\n")
    for name in SHIPPED_FILES:
        size = (target / name).stat().st_size
        if size >= MAX_SHIPPED_BYTES:
            raise RuntimeError(f"{target / name}: {size} B, over {MAX_SHIPPED_BYTES}")
    return summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, metavar="STRATEGY/MACHINE",
                        help="retrain just these policies")  # fmt: skip
    parser.add_argument("--skip-tuned", action="store_true", help="leave the tuned constants")
    parser.add_argument("--skip-oracles", action="store_true", help="leave the oracles")
    parser.add_argument("--work-dir", default="runs/retrain", help="training run directories")
    args = parser.parse_args(argv)
    every = [f"{s}/{m}" for s in LEARNED for m in MACHINES]
    chosen = every if args.only is None else args.only
    for name in chosen:
        if name not in every:
            parser.error(f"--only: unknown {name!r}; known: {every}")
    if not args.skip_tuned:
        subprocess.run([sys.executable, "experiments/tune_constants.py", "--out", str(TUNED_FILE)],
                       check=True, env={**os.environ, "PYTHONPATH": "."})  # fmt: skip
    if not args.skip_oracles:
        subprocess.run([sys.executable, "experiments/oracles.py", "--out", str(ORACLE_FILE)],
                       check=True, env={**os.environ, "PYTHONPATH": "."})  # fmt: skip
    for name in chosen:
        strategy, machine = name.split("/")
        summary = retrain_policy(strategy, machine, Path(args.work_dir))
        print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
