"""A tiny synthetic KITTI dataset in the simulation's layout, written with the roadside.kitti writers.

Frames come from ``roadside.detect3d.pointpillars.synthetic`` (analytic ray casting of vehicles on a flat road,
LiDAR 3.17 m up), so data.py, train.py and predict.py run end to end before the simulated dataset exists.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from roadside.atomic import write_text_atomic
from roadside.config import LidarConfig, RigConfig
from roadside.detect3d.pointpillars.synthetic import corner_buildings, random_vehicle_boxes, raycast_sweep
from roadside.kitti.calib import calib_from_rig, format_calib
from roadside.kitti.labels import KittiLabels, write_labels
from roadside.kitti.meta import FrameMeta, write_meta
from roadside.kitti.velodyne import write_points

#: A reduced beam pattern keeps the fixture fast (the benchmark uses the full 64 x 390).
FIXTURE_LIDAR = LidarConfig(channels=32, points_per_second=160_000)


def pedestrian_boxes(rng: np.random.Generator, count: int, height_m: float, max_distance_m: float) -> np.ndarray:
    """``(count, 7)`` standing people (0.7 x 0.6 x ~1.75 m) on the corners between the arms, lidar frame."""
    out = []
    for _ in range(count):
        corner = rng.integers(4) * np.pi / 2 + np.pi / 4
        r = rng.uniform(9.0, max_distance_m)
        h = rng.uniform(1.6, 1.9)
        x, y = r * np.cos(corner) + rng.uniform(-1, 1), r * np.sin(corner) + rng.uniform(-1, 1)
        out.append([x, y, -height_m + h / 2, 0.7, 0.6, h, rng.uniform(-np.pi, np.pi)])
    return np.asarray(out, dtype=np.float64).reshape(-1, 7)


def write_synthetic_kitti(root: Path, splits: dict[str, int], seed: int = 0, vehicles: int = 12,
                          max_distance_m: float = 40.0, lidar: LidarConfig = FIXTURE_LIDAR,
                          pedestrians: int = 0) -> Path:
    """Write ``root`` with ``splits[name]`` frames per split (``pedestrians`` people on the corners of each,
    labelled ``Pedestrian``, beside the vehicles); returns ``root``."""
    rig = RigConfig()
    calib = calib_from_rig(rig)
    rng = np.random.default_rng(seed)
    train = root / "training"
    for sub in ("velodyne", "calib", "label_velo", "meta"):
        (train / sub).mkdir(parents=True, exist_ok=True)
    (root / "ImageSets").mkdir(parents=True, exist_ok=True)
    frame = 0
    for split, count in splits.items():
        ids = []
        for _ in range(count):
            fid = f"{frame:06d}"
            boxes, types = random_vehicle_boxes(rng, vehicles, rig.height_m, max_distance_m)
            if pedestrians:
                people = pedestrian_boxes(rng, pedestrians, rig.height_m, max_distance_m)
                boxes = np.concatenate([boxes, people])
                types = np.concatenate([types, np.full(len(people), "Pedestrian", dtype="<U16")])
            points, returns = raycast_sweep(boxes, rng, rig.height_m, lidar, corner_buildings(rig.height_m))
            write_points(train / "velodyne" / f"{fid}.bin", points)
            write_text_atomic(train / "calib" / f"{fid}.txt", format_calib(calib))
            write_labels(train / "label_velo" / f"{fid}.txt",
                         KittiLabels.from_lidar_boxes(boxes, calib.Tr_velo_to_cam, types))
            write_meta(train / "meta" / f"{fid}.json", FrameMeta(
                frame_id=fid, scenario=0, time_s=float(frame), track_id=np.array([f"v{i}" for i in range(len(boxes))]),
                vtype=types, num_lidar_points=returns, distance_m=np.hypot(boxes[:, 0], boxes[:, 1]),
                camera_track_id=(), camera_rows=(), camera_visible=()))
            ids.append(fid)
            frame += 1
        write_text_atomic(root / "ImageSets" / f"{split}.txt", "".join(i + "\n" for i in ids))
    write_text_atomic(root / "manifest.json", json.dumps({"synthetic": True, "seed": seed, "frames": frame}) + "\n")
    return root


@pytest.fixture(scope="session")
def synthetic_kitti(tmp_path_factory) -> Path:
    """A 6-frame dataset (4 train, 1 val, 1 test), written once per session."""
    return write_synthetic_kitti(tmp_path_factory.mktemp("kitti"), {"train": 4, "val": 1, "test": 1})


def small_profile(epochs: int = 2, batch_size: int = 2, augment: bool = True, lr: float = 0.003,
                  road_users: tuple[str, ...] = (), **train):
    """The smoke profile with a small roadside360 variant (25.6 m square, thin backbone) for fast tests; with
    ``road_users``, an anchor class for each of them beside the vehicle's."""
    import dataclasses

    from roadside.config import load_profile
    from roadside.config.detect3d import AnchorConfig, AugmentConfig, BackboneConfig, Roadside360Variant

    p = load_profile("smoke")
    variant = Roadside360Variant(point_cloud_range=(-12.8, -12.8, -3.57, 12.8, 12.8, 1.03), max_pillars=3000,
                                 max_pillars_infer=6000, pfn_channels=32,
                                 backbone=BackboneConfig(layer_nums=(1, 1, 1), num_filters=(32, 32, 64),
                                                         num_upsample_filters=(32, 32, 32)),
                                 anchors=AnchorConfig(road_users=tuple(road_users)), num_classes=1 + len(road_users))
    aug = AugmentConfig() if augment else AugmentConfig(rotation_rad=(0.0, 0.0), flip_y=False, scale=(1.0, 1.0))
    budget = dataclasses.replace(p.detect3d.train, epochs=epochs, batch_size=batch_size, augment=aug, lr=lr,
                                 max_train_frames=None, **train)
    return dataclasses.replace(p, detect3d=dataclasses.replace(p.detect3d, roadside360=variant, train=budget))


@pytest.fixture(scope="session")
def near_kitti(tmp_path_factory) -> Path:
    """Vehicles within 11 m (inside :func:`small_profile`'s range): 3 train, 1 test frame."""
    return write_synthetic_kitti(tmp_path_factory.mktemp("near"), {"train": 3, "val": 0, "test": 1}, seed=3,
                                 vehicles=5, max_distance_m=11.0)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """Tests run torch on one thread: their networks are tiny, and on a shared 2-core machine two
    OpenMP threads that wait for each other at every op made a 2 s test take 40 s."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
