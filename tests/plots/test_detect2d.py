"""Plots of notebook 03 draw what they are given."""

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.patches import Rectangle

from roadside.plots.detect2d import plot_ap_by_height, plot_detections, plot_speed, plot_training_curve


def _row(epoch, map50):
    return {"epoch": epoch, "epoch_s": 60.0, "train_box_loss": 2.0 / epoch, "train_cls_loss": 1.5 / epoch,
            "train_dfl_loss": 1.8 / epoch, "map50": map50, "map50_95": map50 / 2}


def test_training_curve_plots_losses_and_map_in_percent():
    fig = plot_training_curve([_row(1, 0.3), _row(2, 0.6), _row(3, 0.8)])
    losses, maps = fig.axes[0], fig.axes[1]
    assert len(losses.lines) == 3
    assert list(maps.lines[0].get_ydata()) == pytest.approx([30, 60, 80])
    single = plot_training_curve([_row(1, 0.3)])  # one epoch: no minutes axis, still a figure
    assert len(single.axes) == 2
    with pytest.raises(ValueError, match="no curve rows"):
        plot_training_curve([])


def test_ap_by_height_has_a_bar_pair_per_band_and_tolerates_empty_bands():
    rows = [{"band": "0-10 px", "num_gt": 5, "ap50": 10.0, "ap50_95": 2.0},
            {"band": "10-25 px", "num_gt": 0, "ap50": math.nan, "ap50_95": math.nan}]
    ax = plot_ap_by_height(rows).axes[0]
    heights = [p.get_height() for p in ax.patches]
    assert heights == [10.0, 0.0, 2.0, 0.0]


def test_speed_bars_mark_the_target():
    timings = {"fast": {"ms_per_image": 20.0, "fps_4cams": 12.5}, "slow": {"ms_per_image": 50.0, "fps_4cams": 5.0}}
    fig = plot_speed(timings)
    ms_ax, fps_ax = fig.axes
    assert [p.get_width() for p in ms_ax.patches] == [20.0, 50.0]
    colors = [p.get_facecolor()[:3] for p in fps_ax.patches]
    assert colors[0] != colors[1]  # above and below 10 Hz differ


def test_detections_grid_draws_truth_and_confident_detections():
    img = np.zeros((48, 64, 3), np.uint8)
    truth = [np.array([[1.0, 1, 10, 10], [20, 20, 30, 30]]), np.zeros((0, 4))]
    det = [np.array([[5.5, 5.5, 9, 9, 0, 0.9], [40, 40, 4, 4, 0, 0.1]]), np.zeros((0, 6))]
    fig = plot_detections([img, img], truth, det, titles=["a", "b"], min_score=0.25)
    first = [p for p in fig.axes[0].patches if isinstance(p, Rectangle)]
    assert len(first) == 3  # two ground-truth boxes, one detection above the score threshold
    assert fig.axes[0].get_title() == "a" and len(fig.axes[0].texts) == 1
