"""Plots of the twin in time (notebook 08): trajectories of the twin's tracks beside SUMO's, and metric bars."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np

from roadside.plots.fusion import SYSTEM_COLORS


def plot_trajectories(tracks: Mapping[int, np.ndarray], truth: Mapping[str, np.ndarray], extent_m: float = 100.0,
                      title: str = "twin tracks (colour = id) over SUMO's trajectories (grey)"):
    """Bird's-eye view, world frame: each twin track ``(T, 3)`` rows ``(time_s, x, y)`` in its own colour
    with its id at its last point, over the ground truth's trajectories in grey. Returns the figure."""

    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    for xy in truth.values():
        ax.plot(xy[:, 1], xy[:, 2], color="0.75", lw=3.5, solid_capstyle="round", zorder=1)
    cmap = plt.get_cmap("tab20")
    for k, (tid, xy) in enumerate(sorted(tracks.items())):
        color = cmap(k % 20)
        ax.plot(xy[:, 1], xy[:, 2], color=color, lw=1.4, zorder=2)
        ax.text(xy[-1, 1], xy[-1, 2], str(tid), color=color, fontsize=7, zorder=3)
    ax.set_xlim(-extent_m, extent_m)
    ax.set_ylim(-extent_m, extent_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_tracking_metrics(summary_rows: list[dict], keys: tuple[str, ...] = ("hota", "mota", "idf1", "twin_f1",
                                                                             "detection_f1"),
                          title: str = "tracking metrics per system (test sequences)"):
    """Grouped bars: each metric (percent) of ``lidar``, ``camera`` and ``fused`` (rows of
    ``TrackingReport.summary_rows``). Returns the figure."""

    fig, ax = plt.subplots(figsize=(8, 4.2))
    x = np.arange(len(keys))
    for i, row in enumerate(summary_rows):
        values = [np.nan_to_num(float(row[k]) if row[k] is not None else np.nan) for k in keys]
        ax.bar(x + (i - 1) * 0.27, values, 0.27, label=row["system"], color=SYSTEM_COLORS.get(row["system"], "grey"))
    ax.set_xticks(x, keys)
    ax.set_ylabel("[%]")
    ax.set_ylim(min(0.0, ax.get_ylim()[0]), 100)
    ax.axhline(0, color="black", lw=0.6)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    return fig
