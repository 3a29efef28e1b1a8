import hashlib

import numpy as np

from roadside.kitti.dataset import KittiDataset
from roadside.twin.synthetic import pseudo_camera, pseudo_detections, pseudo_lidar, write_synthetic_dataset


def digest(root):
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def test_same_seed_same_bytes(tmp_path):
    a = write_synthetic_dataset(tmp_path / "a", frames_per_scenario=2, scenarios=2, seed=7, vehicles=6)
    b = write_synthetic_dataset(tmp_path / "b", frames_per_scenario=2, scenarios=2, seed=7, vehicles=6)
    assert digest(a) == digest(b)
    ds = KittiDataset(a)
    assert ds.frame_ids("train") == ["000000", "000001"] and ds.frame_ids("test") == ["000002", "000003"]
    assert ds.points("000000").shape[1] == 4 and ds.image("000000", 0).shape == (480, 640, 3)


def test_pseudo_detections_are_seeded_and_follow_the_evidence(synthetic_root):
    ds = KittiDataset(synthetic_root)
    fid = ds.frame_ids("test")[0]
    d1 = pseudo_detections(ds, fid, np.random.default_rng(5))
    d2 = pseudo_detections(ds, fid, np.random.default_rng(5))
    np.testing.assert_array_equal(d1.lidar.boxes, d2.lidar.boxes)
    np.testing.assert_array_equal(d1.cameras[2].bbox, d2.cameras[2].bbox)
    boxes = np.tile([20.0, 0, -2.4, 4.3, 1.8, 1.5, 0], (200, 1))
    none = pseudo_lidar(boxes, np.full(200, "Car"), np.zeros(200), np.random.default_rng(0), false_alarms=0.0)
    assert len(none) == 0  # no LiDAR points: never found
    many = pseudo_lidar(boxes, np.full(200, "Car"), np.full(200, 500), np.random.default_rng(0), false_alarms=0.0)
    assert len(many) > 180 and np.all((many.scores > 0) & (many.scores < 1))
    bbox = np.tile([100.0, 200, 160, 240], (300, 1))
    seen = [len(pseudo_camera(bbox, np.full(300, occ), np.random.default_rng(1), false_alarms=0.0)) for occ in (0, 2)]
    assert seen[0] > 270 and seen[1] < 160  # occlusion makes the 2D detector miss more
