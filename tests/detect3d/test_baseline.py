import math

import numpy as np

from roadside.detect3d.baseline import Baseline3dConfig, detect, fit_rectangle, fit_road_plane
from roadside.detect3d.pointpillars.synthetic import corner_buildings, raycast_sweep
from roadside.evaluate.iou import iou_bev


def test_road_plane_fit_ignores_objects():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-40, 40, (5000, 2))
    road = np.column_stack([xy, 0.01 * xy[:, 0] - 0.005 * xy[:, 1] - 3.17 + rng.normal(0, 0.01, 5000)])
    objects = np.column_stack([rng.uniform(-40, 40, (800, 2)), rng.uniform(-3.0, -1.5, 800)])
    a, b, c = fit_road_plane(np.concatenate([road, objects]), -3.17, 0.5)
    np.testing.assert_allclose([a, b, c], [0.01, -0.005, -3.17], atol=2e-3)


def test_rectangle_fit_of_an_l_shape():
    yaw = 0.4
    u, v = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    t = np.linspace(-0.5, 0.5, 60)[:, None]
    centre = np.array([20.0, 5.0])
    # the two sides facing the origin of a 4.6 x 1.9 box
    side = centre - v * 0.95 + t * 4.6 * u
    back = centre - u * 2.3 + t * 1.9 * v
    c, length, width, got_yaw = fit_rectangle(np.concatenate([side, back]))
    np.testing.assert_allclose(c, centre, atol=0.05)
    assert abs(length - 4.6) < 0.05 and abs(width - 1.9) < 0.05
    assert abs(math.sin(got_yaw - yaw)) < 0.02


def _iou(a, b):
    return float(iou_bev(a[None], b[None])[0, 0])


def test_detects_separated_vehicles_and_not_buildings():
    road_z = -3.17
    cars = np.array([[15.0, -5.25, road_z + 0.75, 4.5, 1.8, 1.5, math.pi], [8.0, 5.25, road_z + 0.75, 4.6, 1.85, 1.5, 0.0],
                     [-5.25, 22.0, road_z + 1.0, 5.2, 2.0, 2.0, -math.pi / 2], [2.0, -12.0, road_z + 1.6, 11.5, 2.5, 3.2, 0.0]])  # the bus shows its side
    pts, returns = raycast_sweep(cars, np.random.default_rng(1), obstacles=corner_buildings())
    det = detect(pts, Baseline3dConfig())
    assert np.all(returns > 50)
    for box in cars:
        assert max(_iou(box, d) for d in det.boxes) >= 0.5
    assert not any(np.all(np.abs(d[:2]) > 25) for d in det.boxes)  # nothing on the corner buildings
    assert det.types[np.argmax([_iou(cars[3], d) for d in det.boxes])] == "Bus"
    assert np.all(np.diff(det.scores) <= 0) and np.all((det.scores > 0) & (det.scores < 1))


def test_empty_road_gives_nothing():
    pts, _ = raycast_sweep(np.zeros((0, 7)), np.random.default_rng(2))
    assert len(detect(pts, Baseline3dConfig())) == 0
    assert len(detect(np.zeros((0, 4)), Baseline3dConfig())) == 0
