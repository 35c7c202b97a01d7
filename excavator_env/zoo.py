"""rl-zoo3 on the batched :class:`~excavator_env.envs.sb3.ExcavatorVecEnv`: rl-zoo3's own
``train`` and ``enjoy`` with its documented hook, ``ExperimentManager.default_vec_env_cls``, set.

    python -m excavator_env.zoo train --algo ppo --env excavator_env/Excavator-v0 \\
        --conf-file experiments/configs/rl_zoo3/ppo.yml -f logs
    python -m excavator_env.zoo enjoy --algo ppo --env excavator_env/Excavator-v0 -f logs

Every other argument is rl-zoo3's (``--env-kwargs``, ``--vec-env`` is overridden); its CLI
alone offers only ``DummyVecEnv`` and ``SubprocVecEnv`` over single envs, slower here
(docs/environments.md). Needs the ``zoo`` extra: ``pip install -e ".[zoo]"``.
"""

from __future__ import annotations

import sys

COMMANDS = ("train", "enjoy")


def main(argv: list[str] | None = None) -> None:
    """Run rl-zoo3's ``train`` or ``enjoy`` on ``argv`` (default ``sys.argv[1:]``), the command
    first; a clear error for another command or without rl-zoo3."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in COMMANDS:
        raise SystemExit(f"usage: python -m excavator_env.zoo {{{','.join(COMMANDS)}}} "
                         "[rl-zoo3 arguments]")  # fmt: skip
    try:
        from rl_zoo3 import enjoy, exp_manager, train
    except ImportError as error:
        raise SystemExit('excavator_env.zoo needs rl-zoo3: pip install -e ".[zoo]"') from error

    from excavator_env.envs.sb3 import ExcavatorVecEnv

    exp_manager.ExperimentManager.default_vec_env_cls = ExcavatorVecEnv
    command, *rest = argv
    sys.argv = [f"rl_zoo3.{command}", *rest]
    if "--gym-packages" not in rest:
        sys.argv += ["--gym-packages", "excavator_env"]
    (train.train if command == "train" else enjoy.enjoy)()


if __name__ == "__main__":
    main()
