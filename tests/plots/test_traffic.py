"""Traffic figures from plain arrays: the count matrices side by side, queue panels per approach, speed
histograms; empty inputs give empty panels, not errors."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from roadside.plots.traffic import plot_movement_counts, plot_queues, plot_speed_histograms

ARMS = ("N", "E", "S", "W")
MOVES = ("left", "through", "right", "uturn")


def test_movement_matrix_twin_beside_sumo(tmp_path):
    twin = np.arange(16).reshape(4, 4)
    fig = plot_movement_counts(twin, twin + 1, ARMS, MOVES)
    left, right = fig.axes[0], fig.axes[1]
    assert left.get_title() == "twin" and right.get_title() == "SUMO"
    np.testing.assert_array_equal(left.images[0].get_array(), twin)
    assert [t.get_text() for t in right.texts][:2] == ["1", "2"]
    fig.savefig(tmp_path / "m.png")
    plt.close(fig)
    plt.close(plot_movement_counts(np.zeros((4, 4)), np.zeros((4, 4)), ARMS, MOVES))


def test_queue_panels_and_speed_histograms(tmp_path):
    t = np.arange(10) * 0.1
    q = np.outer(np.arange(10), np.ones(4))
    fig = plot_queues(t, q, q + 1, ARMS)
    assert len(fig.axes) == 4 and len(fig.axes[0].lines) == 2
    fig.savefig(tmp_path / "q.png")
    plt.close(fig)
    plt.close(plot_queues(np.zeros(0), np.zeros((0, 4)), np.zeros((0, 4)), ARMS))
    rng = np.random.default_rng(0)
    speeds = {a: rng.uniform(0, 14, 50) for a in ARMS}
    fig = plot_speed_histograms(speeds, {**speeds, "W": np.zeros(0)})
    assert len(fig.axes) == 4 and len(fig.axes[0].patches) == 2 and len(fig.axes[3].patches) == 1
    fig.savefig(tmp_path / "s.png")
    plt.close(fig)
    plt.close(plot_speed_histograms({a: np.zeros(0) for a in ARMS}, {a: np.zeros(0) for a in ARMS}))
