import matplotlib

matplotlib.use("Agg")

import numpy as np

from roadside.detect3d.pointpillars.synthetic import random_vehicle_boxes, raycast_sweep
from roadside.plots.detect3d import plot_ap_by_band, plot_detections_bev, plot_speed, plot_training_curves

BANDS = ("0-30", "30-50", "50-100", "overall")


def _png(fig, path):
    fig.savefig(path)
    return path.stat().st_size


def test_training_curves_and_ap_bars(tmp_path):
    rows = [{"epoch": e, "loss": 2.0 / e, "cls_loss": 1.0 / e, "box_loss": 0.5 / e, "dir_loss": 0.2, "lr": 1e-3}
            for e in range(1, 5)]
    fig = plot_training_curves({"roadside360": rows, "paper": rows[:2]})
    assert len(fig.axes[0].lines) == 2 and _png(fig, tmp_path / "curve.png") > 10_000
    entry = {"ap3d_r40_iou07": dict(zip(BANDS, (90.0, 60.0, None, 80.0)))}
    entry["whole_100m"] = {"ap3d_r40_iou07": dict(zip(BANDS, (90.0, 60.0, 0.0, 70.0)))}
    fig = plot_ap_by_band({"a": entry, "b": entry})
    assert len(fig.axes[0].patches) == 16 and _png(fig, tmp_path / "ap.png") > 10_000


def test_speed_bars_and_bev(tmp_path):
    speeds = {"pillars": {"fps": 9.0, "ms": 111.0, "fps_best": 12.0, "threads": 1,
                          "stages_ms": {"pillars": 10.0, "network": 90.0, "postprocess": 11.0}},
              "baseline": {"fps": 20.0, "ms": 50.0, "fps_best": 25.0, "threads": 1}}
    fig = plot_speed(speeds)
    assert len(fig.axes[0].patches) == 4 and _png(fig, tmp_path / "speed.png") > 10_000
    rng = np.random.default_rng(0)
    boxes, _ = random_vehicle_boxes(rng, 8)
    pts, _ = raycast_sweep(boxes, rng)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    plot_detections_bev(ax, pts, boxes, boxes[:3] + 0.3, (-30, 30, -30, 30), (0, -39.68, 69.12, 39.68), "t")
    assert ax.get_xlim() == (-30.0, 30.0) and len(ax.collections) >= 3
    assert _png(fig, tmp_path / "bev.png") > 10_000
