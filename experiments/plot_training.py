"""The learning curve of a training run directory, from its TensorBoard events.

    python experiments/plot_training.py runs/train --out docs/figures/jax_ppo_learning_curve.png

Top: the training rollouts' mean reward per control step (every env's step counts, so the curve
is not biased towards the short episodes that end first under a random start). Bottom: each
evaluation's input energy; in ``pump`` mode beside the constant commands at the drive's floor
and ceiling (action -1 and +1) on the same evaluation episode, the simplest alternatives.
"""

import argparse
import os

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from excavator_env.envs.episode import run_episode, stateless
from experiments.evaluate import episode_record, host_series
from experiments.train import env_and_params, load_run_config
from experiments.train_config import TrainConfig

CONSTANT_ACTIONS = {"floor (action -1)": -1.0, "ceiling (action +1)": 1.0}
CONSTANT_STYLES = ("--", ":")


def scalars(run_dir: str) -> dict[str, tuple[list[int], list[float]]]:
    """Every scalar series of the run's TensorBoard events: tag -> (steps, values)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    series: dict[str, tuple[list[int], list[float]]] = {}
    for root, _, files in os.walk(os.path.join(run_dir, "tb")):
        if not any(f.startswith("events.out") for f in files):
            continue
        acc = EventAccumulator(root, size_guidance={"scalars": 0})
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            events = acc.Scalars(tag)
            series[tag] = ([e.step for e in events], [e.value for e in events])
    return series


def constant_inputs(config: TrainConfig) -> dict[str, float]:
    """Input energy [J] of each constant pump command on the run's evaluation episode; empty
    unless the run's action mode is ``pump`` (elsewhere a constant action moves the spools)."""
    if config.env.action_mode != "pump":
        return {}
    core, _, evaluation = env_and_params(config)

    @jax.jit
    def episode(value):
        act, carry0 = stateless(lambda obs: jnp.full(core.action_size, value))
        return run_episode(core, evaluation, jax.random.PRNGKey(0), act, carry0)

    inputs = {}
    for label, value in CONSTANT_ACTIONS.items():
        series = host_series(episode(jnp.float32(value)))
        record = episode_record(core, evaluation, series, label, config.train.seed, "")
        inputs[label] = record["energy_J"]["input"]
    return inputs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    data = scalars(args.run_dir)
    config = load_run_config(args.run_dir)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    steps, values = data["train/reward"]
    top.plot(steps, values, ".-", ms=3)
    top.set_ylabel("training reward per step")
    top.grid(alpha=0.3)
    steps, values = data["eval/input_J"]
    bottom.plot(steps, [v / 1e3 for v in values], "o-", label="learned policy")
    for (label, joules), style in zip(
        constant_inputs(config).items(), CONSTANT_STYLES, strict=False
    ):
        bottom.axhline(joules / 1e3, color="0.3", ls=style, label=f"constant {label}")
    bottom.set_ylabel("evaluation input [kJ]")
    bottom.set_xlabel("environment steps")
    bottom.legend(fontsize=8)
    bottom.grid(alpha=0.3)
    e = config.env
    fig.suptitle(f"{os.path.basename(os.path.normpath(args.run_dir))}: "
                 f"{e.machine} / {e.circuit} / {e.action_mode} on {e.cycle}")  # fmt: skip
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
