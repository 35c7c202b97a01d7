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


def plot_strokes(
    t: np.ndarray, x: np.ndarray, x_ref: np.ndarray | None, path: str, title: str
) -> None:
    """Write a PNG of the cylinder strokes [m], with their references where there are any."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for i, name in enumerate(("boom", "arm", "bucket")):
        (line,) = ax.plot(t, x[:, i], lw=1.5, label=name)
        if x_ref is not None:
            ax.plot(t, x_ref[:, i], "--", color=line.get_color(), lw=1, label=f"{name} reference")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("stroke [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_rig(t: np.ndarray, series: dict[str, np.ndarray], path: str, title: str) -> None:
    """Write a PNG of a rig run: delivery, LS and load pressures [MPa]; section and pump flows
    [l/min]."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    top.plot(t, series["p_pump"] / 1e6, label="delivery")
    top.plot(t, series["p_ls"] / 1e6, label="LS")
    n_sections = series["p_load"].shape[1]
    for i in range(n_sections):
        top.plot(t, series["p_load"][:, i] / 1e6, "--", label=f"load s{i + 1}")
    top.set_ylabel("pressure [MPa]")
    top.legend(ncol=4, fontsize=8)
    for i in range(n_sections):
        bottom.plot(t, series["q_sections"][:, i] * 6e4, label=f"flow s{i + 1}")
    bottom.plot(t, series["q_pump"] * 6e4, label="pump")
    bottom.set_ylabel("flow [l/min]")
    bottom.set_xlabel("time [s]")
    bottom.legend(ncol=3, fontsize=8)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    top.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
