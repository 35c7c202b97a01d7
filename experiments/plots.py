"""Plots of a run: the power distribution over time (like seed 004 Fig. 6)."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from excavator_env.energy import LEDGER_KEYS

POWER_LABELS = {
    "input": "pump input",
    "pump": "pump loss",
    "pav": "PAV",
    "prv": "PRV",
    "valves": "directional valves",
    "hoses": "hoses",
    "actuators": "actuator losses",
    "actuator_work": "actuator work",
}


def plot_power_distribution(t: np.ndarray, powers: dict[str, np.ndarray], path: str, title: str):
    """Write a PNG of each ledger category's mean power per control interval [kW]."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for key in LEDGER_KEYS:
        if key in POWER_LABELS:
            ax.plot(t, powers[key] / 1e3, label=POWER_LABELS[key], lw=1.2 if key != "input" else 2)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("power [kW]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(ncol=4, fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_strokes(t: np.ndarray, x: np.ndarray, x_ref: np.ndarray, path: str, title: str):
    """Write a PNG of the cylinder strokes and their references [m]."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for i, name in enumerate(("boom", "arm", "bucket")):
        (line,) = ax.plot(t, x_ref[:, i], "--", lw=1, label=f"{name} reference")
        ax.plot(t, x[:, i], color=line.get_color(), lw=1.5, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("stroke [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
