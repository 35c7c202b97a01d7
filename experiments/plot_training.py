"""The learning curve of a training run directory, from its TensorBoard events.

    python experiments/plot_training.py runs/train --out docs/figures/jax_ppo_learning_curve.png

Plots the training episodes' mean return and each evaluation's input energy against env steps.
"""

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    data = scalars(args.run_dir)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    steps, values = data["train/episode_return"]
    top.plot(steps, values, ".-", ms=3)
    top.set_ylabel("training episode return")
    top.grid(alpha=0.3)
    steps, values = data["eval/input_J"]
    bottom.plot(steps, [v / 1e3 for v in values], "o-")
    bottom.set_ylabel("evaluation input [kJ]")
    bottom.set_xlabel("environment steps")
    bottom.grid(alpha=0.3)
    fig.suptitle(os.path.basename(os.path.normpath(args.run_dir)))
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
