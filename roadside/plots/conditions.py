"""Plots of the conditions study (notebook 11): one frame under every condition, and the scores against
fog visibility and rain rate."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roadside.kitti.dataset import KittiDataset
from roadside.plots.bev import plot_bev

#: Series of :func:`plot_conditions_curves`: row key -> (label, colour, line style).
CURVES = {
    "2d ap50": ("camera 2D AP50", "#1f77b4", "--"),
    "3d ap r40 iou0.7": ("LiDAR 3D AP R40", "#ff7f0e", "--"),
    "f1 camera": ("camera-only F1", "#1f77b4", "-"),
    "f1 lidar": ("LiDAR-only F1", "#ff7f0e", "-"),
    "f1 fused": ("fused twin F1", "#d62728", "-"),
}


def plot_condition_frames(sets: dict[str, str | Path], frame_id: str, bev_extent_m: float = 60.0):
    """Rows: the conditions (``name -> dataset folder``); columns: the four cameras and the bird's-eye LiDAR
    sweep of frame ``frame_id`` (lidar frame, coloured by height)."""
    names = list(sets)
    cams = KittiDataset(next(iter(sets.values()))).num_cameras()
    fig, axes = plt.subplots(len(names), cams + 1, figsize=(3.0 * (cams + 1), 2.4 * len(names)),
                             gridspec_kw={"width_ratios": [4 / 3] * cams + [1.0]}, squeeze=False)
    for i, name in enumerate(names):
        ds = KittiDataset(sets[name])
        for k in range(cams):
            ax = axes[i, k]
            ax.imshow(ds.image(frame_id, k))
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(f"camera {k}", fontsize=9)
            if k == 0:
                ax.set_ylabel(name, fontsize=10)
        ax = axes[i, cams]
        pts = ds.points(frame_id)
        plot_bev(ax, pts, extent_m=bev_extent_m, color_by="z", s=0.4)
        ax.set_title(f"{len(pts)} points" if i else f"LiDAR, {len(pts)} points", fontsize=9)
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.tick_params(labelsize=6)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / fig.get_figheight()))  # room for the title above the camera names
    fig.suptitle(f"frame {frame_id} under every condition (same traffic, same seed)", y=0.999, va="top")
    return fig


def plot_conditions_curves(rows: list[dict]):
    """Two panels: scores (percent) against fog visibility and against rain rate, clear weather a dotted
    level (rows of :class:`roadside.robustness.ConditionsStudy`)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    clear = next((r for r in rows if r["kind"] == "clear"), None)
    for ax, kind, xlabel in ((axes[0], "fog", "fog visibility [m]"), (axes[1], "rain", "rain rate [mm/h]")):
        sel = sorted((r for r in rows if r["kind"] == kind), key=lambda r: r["value"])
        x = [r["value"] for r in sel]
        for key, (label, colour, style) in CURVES.items():
            y = [np.nan if r[key] is None or (isinstance(r[key], float) and math.isnan(r[key])) else r[key] for r in sel]
            if sel:
                ax.plot(x, y, style, marker="o", color=colour, label=label)
            if clear is not None and clear[key] is not None:
                ax.axhline(clear[key], color=colour, linestyle=":", linewidth=0.8)
        if kind == "fog" and sel:
            ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("percent")
        ax.set_ylim(0, 100)
        ax.set_title(f"{kind} ({len(sel)} levels; dotted: clear)" if sel else f"{kind}: no test set")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


#: Panels of :func:`plot_mix_comparison`: row key -> panel title.
COMPARED_PANELS = {
    "2d ap50": "camera 2D AP50",
    "3d ap r40 iou0.7": "LiDAR 3D AP R40 (IoU 0.7)",
    "f1 fused": "fused twin F1",
    "fused - best single": "fused F1 - better single sensor",
}
#: Bar colour of each training set.
TRAINING_COLOURS = {"clear": "#7f7f7f", "mix": "#2ca02c"}


def plot_mix_comparison(rows: list[dict], goal_gain_points: float | None = None):
    """One panel per measure of :data:`COMPARED_PANELS`: a bar per condition and training set (rows of
    :func:`roadside.condition_detectors.score_condition_detectors`, each with its ``training``); the fusion-gain
    panel draws ``goal_gain_points`` as a dashed line."""
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    trainings = list(dict.fromkeys(r["training"] for r in rows))
    by = {(r["training"], r["condition"]): r for r in rows}
    fig, axes = plt.subplots(len(COMPARED_PANELS), 1, figsize=(max(8.0, 0.9 * len(conditions) + 2), 10.5), sharex=True)
    x = np.arange(len(conditions))
    width = 0.8 / max(len(trainings), 1)
    for ax, (key, title) in zip(axes, COMPARED_PANELS.items()):
        for i, training in enumerate(trainings):
            y = [float(by[(training, c)][key]) if (training, c) in by and by[(training, c)][key] is not None
                 else np.nan for c in conditions]
            ax.bar(x + (i - (len(trainings) - 1) / 2) * width, y, width, label=f"trained on {training}",
                   color=TRAINING_COLOURS.get(training))
        if key == "fused - best single":
            ax.axhline(0.0, color="black", linewidth=0.6)
            if goal_gain_points is not None:
                ax.axhline(goal_gain_points, color="#d62728", linestyle="--", linewidth=0.9,
                           label=f"goal +{goal_gain_points:g}")
            ax.set_ylabel("F1 points")
        else:
            ax.set_ylim(0, 100)
            ax.set_ylabel("percent")
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[-1].get_legend_handles_labels()  # the training sets and, there, the goal line
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=9, frameon=False)
    axes[-1].set_xticks(x, conditions, rotation=30)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / fig.get_figheight()))  # room for the legend above the panels
    return fig
