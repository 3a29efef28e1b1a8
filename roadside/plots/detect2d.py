"""Plots of the camera detector (notebook 03): training curve, AP by box height, speed, detections."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from roadside.detect2d.predict import rows_to_xyxy
from roadside.plots.camera import draw_image_with_boxes


def plot_training_curve(rows: Sequence[Mapping[str, float]], title: str = ""):
    """Two panels from ``curve.csv`` rows (:func:`roadside.detect2d.train.read_curve`): the training
    losses per epoch, and validation mAP50 / mAP50-95 (percent) against epochs and minutes."""

    if not rows:
        raise ValueError("no curve rows to plot (has the run finished an epoch?)")
    epochs = np.array([r["epoch"] for r in rows])
    minutes = np.cumsum([r["epoch_s"] for r in rows]) / 60
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    for key, label in (("train_box_loss", "box (CIoU)"), ("train_cls_loss", "class (BCE)"), ("train_dfl_loss", "DFL")):
        a.plot(epochs, [r[key] for r in rows], "o-", ms=3, label=label)
    a.set_xlabel("epoch")
    a.set_ylabel("training loss")
    a.legend()
    a.grid(alpha=0.3)
    b.plot(epochs, [100 * r["map50"] for r in rows], "o-", ms=3, label="mAP50 (val)")
    b.plot(epochs, [100 * r["map50_95"] for r in rows], "s-", ms=3, label="mAP50-95 (val)")
    b.set_xlabel("epoch")
    b.set_ylabel("percent")
    b.set_ylim(0, 100)
    b.grid(alpha=0.3)
    b.legend(loc="lower right")
    if len(rows) > 1:  # a second axis needs two epochs to map between epochs and minutes
        top = b.secondary_xaxis("top", functions=(lambda e: np.interp(e, epochs, minutes),
                                                  lambda m: np.interp(m, minutes, epochs)))
        top.set_xlabel("training minutes (incl. validation)")
    else:
        b.set_xlim(epochs[0] - 0.5, epochs[0] + 0.5)
        b.set_title(f"after {minutes[-1]:.1f} min", fontsize=9)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_ap_by_height(rows: Sequence[Mapping], title: str = "AP by ground-truth box height"):
    """Bars of AP50 and AP50-95 per height band (:func:`roadside.detect2d.report.ap_by_height`),
    the band's number of vehicles under each pair."""

    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.arange(len(rows))
    ap50 = [np.nan_to_num(r["ap50"]) for r in rows]
    ap = [np.nan_to_num(r["ap50_95"]) for r in rows]
    ax.bar(x - 0.2, ap50, 0.4, label="AP50")
    ax.bar(x + 0.2, ap, 0.4, label="AP50-95")
    for xi, v in zip(x, ap50):
        ax.text(xi - 0.2, v + 1, f"{v:.0f}", ha="center", fontsize=8)
    ax.set_xticks(x, [f"{r['band']}\n(n={r['num_gt']})" for r in rows])
    ax.set_ylabel("percent")
    ax.set_ylim(0, 105)
    ax.legend(loc="upper left")
    ax.grid(axis="y", alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def plot_speed(timings: Mapping[str, Mapping], target_fps_4cams: float = 10.0, title: str = ""):
    """Horizontal bars per variant (``Timing.as_dict()`` by name): milliseconds per image, and frames
    of all four cameras per second against the target (dashed)."""

    names = list(timings)
    ms = [timings[n]["ms_per_image"] for n in names]
    fps = [timings[n]["fps_4cams"] for n in names]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 0.45 * len(names) + 1.6), sharey=True)
    y = np.arange(len(names))
    a.barh(y, ms, color="#4c72b0")
    a.set_yticks(y, names)
    a.invert_yaxis()
    a.set_xlabel("ms per image (letterbox, network, NMS)")
    b.barh(y, fps, color=["#55a868" if f >= target_fps_4cams else "#c44e52" for f in fps])
    b.axvline(target_fps_4cams, ls="--", color="black", lw=1)
    b.set_xlabel(f"frames of 4 cameras per second (target {target_fps_4cams:g} Hz)")
    for ax in (a, b):
        ax.grid(axis="x", alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_detections(images: Sequence[np.ndarray], truth: Sequence[np.ndarray], detections: Sequence[np.ndarray],
                    titles: Sequence[str] | None = None, min_score: float = 0.25, columns: int = 2):
    """A grid of camera images: ground-truth boxes (green) and detections with score >= ``min_score``
    (red, score written above), from ``(M, 4)`` label boxes and Eq. (8) rows ``(n, 6)`` per image."""

    rows_n = int(np.ceil(len(images) / columns))
    fig, axes = plt.subplots(rows_n, columns, figsize=(7 * columns, 5.3 * rows_n), squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i >= len(images):
            ax.set_axis_off()
            continue
        det = np.asarray(detections[i]).reshape(-1, 6)
        det = det[det[:, 5] >= min_score]
        xyxy = rows_to_xyxy(det)
        draw_image_with_boxes(ax, images[i], bbox=truth[i], title=titles[i] if titles else None)
        draw_image_with_boxes(ax, images[i], bbox=xyxy, color_2d="red")
        for (x0, y0, _, _), s in zip(xyxy, det[:, 5]):
            ax.text(x0, y0 - 2, f"{s:.2f}", color="red", fontsize=6)
    fig.tight_layout()
    return fig
