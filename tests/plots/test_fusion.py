import matplotlib

matplotlib.use("Agg")

from roadside.plots.fusion import plot_gain_by_band, plot_threshold_sweep


def test_band_bars_and_sweep_heatmap(tmp_path):
    bands = [{"band": "0-30m", "num_gt": 10, "f1 lidar": 80.0, "f1 camera": 70.0, "f1 fused": 85.0},
             {"band": "30-50m", "num_gt": 5, "f1 lidar": float("nan"), "f1 camera": 40.0, "f1 fused": 45.0}]
    fig = plot_gain_by_band(bands)
    assert len(fig.axes[0].patches) == 6
    fig.savefig(tmp_path / "a.png")
    rows = [{"system": "fused", "lidar_threshold": lt, "camera_threshold": ct, "f1": 50 + 10 * lt + ct}
            for lt in (0.3, 0.5) for ct in (0.3, 0.5, 0.7)] + [{"system": "lidar", "lidar_threshold": 0.3,
                                                                 "camera_threshold": None, "f1": 1.0}]
    fig = plot_threshold_sweep(rows)
    image = fig.axes[0].images[0].get_array()
    assert image.shape == (2, 3) and float(image[1, 2]) == 50 + 5 + 0.7
    fig.savefig(tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 5000
