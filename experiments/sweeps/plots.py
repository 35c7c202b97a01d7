"""A sweep's figures: two metrics' scatter with the Pareto front, and a metric against an axis
with the spread over seeds."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np

from experiments.plots import plt


def pareto_front(points: np.ndarray) -> np.ndarray:
    """[bool] (n,) which of ``points`` (n, 2), both to be minimised, no other point dominates."""
    keep = np.ones(len(points), dtype=bool)
    for i, p in enumerate(points):
        dominated = np.all(points <= p, axis=1) & np.any(points < p, axis=1)
        keep[i] = not dominated.any()
    return keep


def _ok(rows: list[dict[str, Any]], *metrics: str) -> list[dict[str, Any]]:
    return [r for r in rows if r["status"] == "ok" and all(m in r["metrics"] for m in metrics)]


def plot_pareto(
    rows: list[dict[str, Any]], x: str, y: str, path: str, label: str | None, title: str = ""
) -> None:
    """Every finished trial at (``x``, ``y``) metrics, coloured by axis ``label``'s value where
    given; the Pareto front (both minimised) marked and joined."""
    rows = _ok(rows, x, y)
    points = np.array([[r["metrics"][x], r["metrics"][y]] for r in rows]).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    groups: dict[Any, list[int]] = defaultdict(list)
    for i, r in enumerate(rows):
        groups[None if label is None else str(r["axes"][label])].append(i)
    for value, members in groups.items():
        ax.scatter(points[members, 0], points[members, 1], s=22, alpha=0.8,
                   label=None if value is None else f"{label} = {value}")  # fmt: skip
    if len(points):
        front = points[pareto_front(points)]
        front = front[np.argsort(front[:, 0])]
        ax.plot(front[:, 0], front[:, 1], "k-", lw=1.0, marker="o", mfc="none", ms=9,
                label="Pareto front")  # fmt: skip
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{title}{': ' if title else ''}{len(rows)} trials", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_axis(rows: list[dict[str, Any]], axis: str, metric: str, path: str) -> None:
    """``metric`` against ``axis``: one line per setting of the other axes, the mean over seeds
    with their range as a band."""
    rows = _ok(rows, metric)
    lines: dict[str, dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        others = ", ".join(f"{k}={v}" for k, v in r["axes"].items() if k != axis)
        lines[others][float(r["axes"][axis])].append(r["metrics"][metric])
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for others, by_value in lines.items():
        xs = np.array(sorted(by_value))
        values = [np.asarray(by_value[v]) for v in xs]
        mean = np.array([v.mean() for v in values])
        (line,) = ax.plot(xs, mean, marker="o", ms=3, lw=1.2, label=others or None)
        low, high = np.array([v.min() for v in values]), np.array([v.max() for v in values])
        ax.fill_between(xs, low, high, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel(axis)
    ax.set_ylabel(f"{metric} (mean, band: seeds' range)")
    ax.grid(alpha=0.3)
    if any(lines):
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
