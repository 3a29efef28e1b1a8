import matplotlib

matplotlib.use("Agg")

from roadside.config import PlacementConfig
from roadside.plots.placement import plot_ap_against_coverage


def test_ap_against_coverage_draws_every_band_and_labels_each_height(tmp_path):
    lidar = [{"height_m": h, "band": b, "share_lidar": s, "ap3d_r40_iou05": a, "ap3d_r40_iou07": a / 2}
             for h, k in ((3.17, 0), (10.0, 10)) for b, s, a in (("0-30", 90 + k / 2, 80.0 + k), ("30-50", 60 + k, 40.0 + k))]
    lidar.append({"height_m": 5.0, "band": "50-100", "share_lidar": 10.0, "ap3d_r40_iou05": None,
                  "ap3d_r40_iou07": None})  # no test vehicle in that band: not drawn
    camera = [{"height_m": 3.17, "share_camera": 50.0, "camera_ap50": 60.0},
              {"height_m": 10.0, "share_camera": 70.0, "camera_ap50": 65.0}]
    fig = plot_ap_against_coverage(lidar, camera, PlacementConfig())
    ax_l, ax_c = fig.axes
    labels = ax_l.get_legend_handles_labels()[1]
    assert labels == ["0-30 m, IoU 0.5", "0-30 m, IoU 0.7", "30-50 m, IoU 0.5", "30-50 m, IoU 0.7"]
    assert sorted(t.get_text() for t in ax_l.texts) == ["10 m", "10 m", "3.17 m", "3.17 m"]
    assert sorted(t.get_text() for t in ax_c.texts) == ["10 m", "3.17 m"]
    fig.savefig(tmp_path / "ap.png")
    assert (tmp_path / "ap.png").stat().st_size > 10_000


def test_bev_ap_is_drawn_where_the_rows_have_it():
    lidar = [{"height_m": h, "band": "0-30", "share_lidar": s, "ap3d_r40_iou05": 90.0, "ap3d_r40_iou07": 40.0,
              "apbev_r40_iou07": 70.0 + h} for h, s in ((3.17, 84.0), (10.0, 88.0))]
    fig = plot_ap_against_coverage(lidar, [], PlacementConfig())
    assert fig.axes[0].get_legend_handles_labels()[1] == ["0-30 m, IoU 0.5", "0-30 m, IoU 0.7", "0-30 m, BEV IoU 0.7"]
