"""Plots of a run: the power distribution over time (like seed 004 Fig. 6), and of a benchmark:
loss breakdowns, Sankey diagrams, input energy against tracking."""

import logging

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
    "compensators": "compensators",
    "hoses": "hoses",
    "actuators": "actuator losses",
    "actuator_work": "actuator work",
}


def plot_power_distribution(t: np.ndarray, powers: dict[str, np.ndarray], path: str, title: str):
    """Write a PNG of each ledger category's mean power per control interval [kW]."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    _draw_power(ax, t, powers)
    ax.set_xlabel("time [s]")
    ax.set_title(title)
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


LOSS_COLOURS = {
    "pump": "tab:blue",
    "pav": "tab:orange",
    "prv": "tab:red",
    "valves": "tab:green",
    "compensators": "tab:olive",
    "hoses": "tab:purple",
    "actuators": "tab:brown",
    "actuator_work": "tab:gray",
}


def _label(record: dict) -> str:
    kind = record["kind"]
    return record["strategy"] if kind == "baseline" else f"{record['strategy']}\n({kind})"


def plot_loss_breakdown(records: list[dict], path: str) -> None:
    """Write a PNG of stacked bars: each strategy's energy per ledger category [kJ], one panel
    per machine and cycle; the bound is a hatched bar of its input (first seed only)."""
    seed = records[0]["seed"]
    cases = list(dict.fromkeys((r["machine"], r["cycle"]) for r in records))
    machines = list(dict.fromkeys(m for m, _ in cases))
    cycles = list(dict.fromkeys(c for _, c in cases))
    fig, axes = plt.subplots(len(machines), len(cycles), figsize=(5.5 * len(cycles),
                             4.2 * len(machines)), squeeze=False)  # fmt: skip
    for (machine, cycle), ax in zip(
        [(m, c) for m in machines for c in cycles], axes.ravel(), strict=True
    ):
        case = [
            r for r in records if (r["machine"], r["cycle"], r["seed"]) == (machine, cycle, seed)
        ]
        for i, r in enumerate(case):
            if r["kind"] == "bound":
                ax.bar(i, r["energy_J"]["input"] / 1e3, color="white", edgecolor="black",
                       hatch="//", label="gross positive work (bound)")  # fmt: skip
                continue
            bottom = 0.0
            for key, colour in LOSS_COLOURS.items():
                value = max(r["energy_J"][key], 0.0) / 1e3
                ax.bar(i, value, bottom=bottom, color=colour, label=POWER_LABELS.get(key, key))
                bottom += value
            ax.plot(i, r["energy_J"]["input"] / 1e3, "k_", ms=18)
        ax.set_xticks(range(len(case)), [_label(r) for r in case], rotation=30, ha="right",
                      fontsize=7)  # fmt: skip
        ax.set_ylabel("energy [kJ]")
        ax.set_title(f"{machine} / {cycle}", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    fig.legend(unique.values(), unique.keys(), ncol=5, fontsize=8, loc="lower center")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _draw_power(ax, t: np.ndarray, powers: dict[str, np.ndarray]) -> None:
    for key in LEDGER_KEYS:
        if key in POWER_LABELS:
            ax.plot(t, powers[key] / 1e3, label=POWER_LABELS[key], lw=1.2 if key != "input" else 2)
    ax.set_ylabel("power [kW]")
    ax.grid(alpha=0.3)


def plot_power_panels(
    panels: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]], path: str, title: str
) -> None:
    """Write a PNG of each strategy's power per ledger category over time [kW], one panel per
    strategy (``panels[strategy] = (t, powers)``), shared axes."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.4 * len(panels)), sharex=True,
                             sharey=True, squeeze=False)  # fmt: skip
    for ax, (strategy, (t, powers)) in zip(axes[:, 0], panels.items(), strict=True):
        _draw_power(ax, t, powers)
        ax.set_title(strategy, fontsize=9)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].legend(ncol=5, fontsize=7, loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sankey(records: list[dict], path: str, title: str) -> None:
    """Write a PNG of an energy-flow (Sankey) diagram per strategy: input in, each loss out, the
    rest (net actuator work, stored, residual) as ``to the front``."""
    from matplotlib.sankey import Sankey

    # Sankey fixes the aspect ratio and says so once per panel at INFO level
    logging.getLogger("matplotlib.axes._base").setLevel(logging.WARNING)

    fig, axes = plt.subplots(1, len(records), figsize=(4.2 * len(records), 4.6), squeeze=False)
    for ax, r in zip(axes[0], records, strict=True):
        energy = r["energy_J"]
        total = energy["input"]
        losses = {
            k: energy[k] for k in LOSS_COLOURS if k != "actuator_work" and energy[k] > 0.005 * total
        }
        rest = total - sum(losses.values())
        flows = [total, *(-v for v in losses.values()), -rest]
        front = "to the front" if rest >= 0.0 else "from the front"
        labels = ["input", *(POWER_LABELS.get(k, k) for k in losses), front]
        sankey = Sankey(ax=ax, scale=1.0 / total, unit=None, format="%.0f", gap=0.3)
        orientations = [0, *([1, -1] * len(losses))[: len(losses)], 0]
        sankey.add(flows=flows, labels=[f"{lab}\n{abs(f) / 1e3:.1f} kJ" for lab, f in
                   zip(labels, flows, strict=True)], orientations=orientations,
                   pathlengths=[0.3] * len(flows), facecolor="tab:cyan")  # fmt: skip
        for text in sankey.finish()[0].texts:
            text.set_fontsize(7)
        ax.set_title(_label(r).replace("\n", " "), fontsize=9)
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_energy_tracking(
    records: list[dict], families: dict[str, list[dict]], budget_rms: float, path: str,
    title: str,
) -> None:  # fmt: skip
    """Input energy [kJ] against the worst actuator's tracking RMS [% of stroke]: each record as
    a point (marker by ``kind``), each tuned constant's family over its first setting as a curve
    (rows with ``input_J`` and ``rms_share_of_stroke``; :func:`baselines.tuned.load_family`),
    the tracking budget as a vertical line."""
    markers = {"baseline": "o", "reference": "s", "learned": "^", "oracle": "*"}
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, rows in families.items():
        rms = [100 * r["rms_share_of_stroke"] for r in rows]
        ax.plot(rms, [r["input_J"] / 1e3 for r in rows], "-", lw=1, alpha=0.6,
                label=f"{name}: over its first setting")  # fmt: skip
    for r in records:
        rms, energy = 100 * r["tracking"]["rms_share_of_stroke"], r["energy_J"]["input"] / 1e3
        ax.plot(rms, energy, markers.get(r["kind"], "x"), ms=7,
                label=f"{r['strategy']} ({r['kind']})")  # fmt: skip
    ax.axvline(100 * budget_rms, color="0.3", ls="--", lw=1, label="tracking budget")
    ax.set_xscale("log")
    ax.set_xlabel("worst actuator's tracking RMS [% of stroke]")
    ax.set_ylabel("input energy [kJ]")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_learned_commands(
    panels: dict[str, dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]],
    command_labels: dict[str, str],
    path: str,
    title: str,
) -> None:
    """Each learned strategy's pump command and margin over the cycle beside its tuned
    constant's and its oracle's: ``panels[learned][name] = (t [s], command, margin [Pa])`` for
    the learned strategy, the tuned constant it is compared with and its oracle;
    ``command_labels[learned]`` names the command and its unit. One row per learned strategy:
    command (left), margin (right)."""
    fig, axes = plt.subplots(len(panels), 2, figsize=(12, 2.6 * len(panels)), squeeze=False)
    for row, (learned, lines) in zip(axes, panels.items(), strict=True):
        for name, (t, command, margin) in lines.items():
            row[0].plot(t, command, lw=0.9, label=name)
            row[1].plot(t, margin / 1e6, lw=0.9, label=name)
        row[0].set_ylabel(command_labels[learned])
        row[1].set_ylabel("margin p_pump - p_LS [MPa]")
        for ax in row:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
