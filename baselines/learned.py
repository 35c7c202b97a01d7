"""Learned strategies: the shipped policy checkpoints that the benchmark runs as controllers.

Each learned strategy (``kind: "learned"`` in :data:`baselines.STRATEGIES`) has one checkpoint
per machine, ``baselines/policies/<strategy>/<machine>/``: the policy (``policy.safetensors``,
``policy.json``, :mod:`controllers.policy`), the training config it was made from
(``config.resolved.yaml``, a copy of ``experiments/configs/train/learned/<strategy>_<machine>.yaml``
resolved) and its recorded evaluation (``eval.json``: the deterministic full training cycle from
step 0, randomisation off). ``policy.json`` carries the plant's code fingerprint
(:func:`excavator_env.fingerprint.code_fingerprint`); a checkpoint made on another plant is
refused by name. ``python experiments/retrain_shipped.py`` regenerates them.
"""

from pathlib import Path

POLICY_DIR = Path(__file__).parent / "policies"
TRAIN_CONFIG_DIR = Path(__file__).parent.parent / "experiments" / "configs" / "train" / "learned"
EVALUATION_FILE = "eval.json"
CONFIG_FILE = "config.resolved.yaml"


def checkpoint_dir(strategy: str, machine: str) -> Path:
    """Where the shipped checkpoint of ``strategy`` on ``machine`` lies."""
    return POLICY_DIR / strategy / machine


def train_config_path(strategy: str, machine: str) -> Path:
    """The training config that makes the shipped checkpoint of ``strategy`` on ``machine``."""
    return TRAIN_CONFIG_DIR / f"{strategy}_{machine}.yaml"
