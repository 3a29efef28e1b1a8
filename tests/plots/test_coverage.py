import matplotlib

matplotlib.use("Agg")

import numpy as np

from roadside.config import RigConfig, TrafficConfig
from roadside.plots.coverage import lane_polygon, network_polygons, plot_coverage
from roadside.sim.network import build_network


def test_lane_polygon_of_straight_lane():
    poly = lane_polygon(np.array([[0.0, 0.0], [10.0, 0.0]]), 3.5)
    np.testing.assert_allclose(poly, [[0, 1.75], [10, 1.75], [10, -1.75], [0, -1.75]])


def test_coverage_map_draws_network_and_sensors(tmp_path):
    net = build_network(TrafficConfig(), tmp_path).net
    polys = network_polygons(net)
    assert len(polys["road"]) == 16 and len(polys["sidewalk"]) == 8 and len(polys["crossing"]) == 4
    ax = plot_coverage(net, RigConfig())
    labels = ax.get_legend_handles_labels()[1]
    assert sum(lab.startswith("camera") for lab in labels) == 4 and any("LiDAR range 100 m" in lab for lab in labels)
    ax.figure.savefig(tmp_path / "fig1.png")
    assert (tmp_path / "fig1.png").stat().st_size > 10_000
