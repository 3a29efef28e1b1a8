"""roadside.twin.lidar_noise: the LiDAR boxes' centre noise by range, measured and fitted."""

import numpy as np
import pytest

from roadside.detections.state import concat_objects
from roadside.twin.lidar_noise import RANGE_BINS_M, centre_errors, fit_lidar_noise
from roadside.twin.truth import FrameTruth


def _truth(boxes: np.ndarray) -> FrameTruth:
    g = len(boxes)
    return FrameTruth("0", boxes, np.full(g, "Car"), np.full(g, 50), np.full((1, g), -1), np.full((1, g, 4), np.nan),
                      np.full((1, g), 3), np.arange(g), 0.0, 0)


def _state(boxes: np.ndarray):
    n = len(boxes)
    return concat_objects("0", 0.0, [{"types": np.full(n, "Car"), "sources": np.full(n, "lidar"), "boxes": boxes,
                                      "scores": np.ones(n), "lidar_scores": np.ones(n), "camera_scores": np.full(n, np.nan),
                                      "cameras": np.full(n, -1), "bbox": np.full((n, 4), np.nan),
                                      "lidar_index": np.arange(n), "camera_index": np.full(n, -1)}])


def test_the_fit_recovers_a_known_range_model():
    rng = np.random.default_rng(0)
    sigma_m, range_m = 0.2, 40.0
    truths, states = [], []
    for _ in range(200):
        r = rng.uniform(2, 99, 12)
        a = rng.uniform(-np.pi, np.pi, 12)
        gt = np.zeros((12, 7))
        gt[:, 0], gt[:, 1] = r * np.cos(a), r * np.sin(a)
        out = gt.copy()
        out[:, :2] += rng.normal(size=(12, 2)) * (sigma_m * (1 + (r / range_m) ** 2))[:, None]
        truths.append(_truth(gt))
        states.append(_state(out[rng.permutation(12)]))  # the order of the boxes does not matter
    r, e = centre_errors(states, truths, (0.0, 0.0), radius_m=4.0)
    assert len(r) > 0.95 * 2400 and e.shape == (len(r), 2)  # far boxes beyond 4 m are false alarms, not noise
    fit = fit_lidar_noise(r, e)
    assert fit.sigma_m == pytest.approx(sigma_m, rel=0.1) and fit.sigma_range_m == pytest.approx(range_m, rel=0.1)
    assert [row["bin"] for row in fit.rows] == [f"{lo:g}-{hi:g} m" for lo, hi in RANGE_BINS_M]
    assert fit.rows[-1]["rms_m"] > 5 * fit.rows[0]["rms_m"] and fit.fitted and "fitted" in fit.describe()
    assert all(abs(row["model_m"] - row["rms_m"]) < 0.25 * row["rms_m"] for row in fit.rows[:8])


def test_too_few_pairs_and_mismatched_lengths_are_errors():
    with pytest.raises(ValueError, match="need 2"):
        fit_lidar_noise(np.array([5.0, 6.0]), np.zeros((2, 2)))
    kept = fit_lidar_noise(np.array([5.0, 6.0]), np.full((2, 2), 0.1), fallback=(0.25, 35.0))
    assert (kept.sigma_m, kept.sigma_range_m, kept.fitted) == (0.25, 35.0, False)
    assert kept.rows[0]["pairs"] == 2 and "configured values" in kept.describe()
    with pytest.raises(ValueError, match="1 states against 2 frames"):
        centre_errors([_state(np.zeros((0, 7)))], [_truth(np.zeros((0, 7)))] * 2, (0.0, 0.0))


def test_measure_lidar_noise_fits_the_lidar_systems_boxes(tmp_path):
    from roadside.config import RigConfig
    from roadside.config.fusion import FusionConfig
    from roadside.fusion.sensors import SensorGeometry
    from roadside.kitti.dataset import KittiDataset
    from roadside.twin.gain import fuse_system
    from roadside.twin.lidar_noise import measure_lidar_noise
    from roadside.twin.synthetic import pseudo_detections, write_synthetic_dataset
    from roadside.twin.truth import frame_truth

    rig = RigConfig()
    root = write_synthetic_dataset(tmp_path / "seq", frames_per_scenario=20, scenarios=2, seed=4, vehicles=10, dt_s=0.1)
    ds = KittiDataset(root)
    ids = ds.frame_ids("train") + ds.frame_ids("test")
    rng = np.random.default_rng(0)
    truths = [frame_truth(ds, f, rig) for f in ids]
    dets = [pseudo_detections(ds, f, rng) for f in ids]
    calibs = [ds.calib(f) for f in ids]
    fit = measure_lidar_noise(truths, dets, calibs, rig, FusionConfig(), fallback=(0.25, 35.0))
    # the same pairs as fusing each frame on its own
    states = [fuse_system("lidar", d, SensorGeometry.of(c, rig), FusionConfig()) for d, c in zip(dets, calibs)]
    r, _ = centre_errors(states, truths, rig.pole_xy_m)
    assert sum(row["pairs"] for row in fit.rows) == len(r) > 0
    assert fit.sigma_m > 0 and fit.sigma_range_m > 0
