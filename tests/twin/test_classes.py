import dataclasses

import numpy as np

from roadside.config.fusion import FusionConfig
from roadside.detections.frames import FrameDetections, LidarDetections
from roadside.twin.classes import CLASSES, choose_matched_class, class_confusion
from tests.twin.conftest import RIG


def _as_people(frames):
    """The synthetic frames with every van a pedestrian, in the truth and for the LiDAR; the cameras say vehicle."""
    ds, ids, truths, dets, _, _ = frames
    people = [dataclasses.replace(t, types=np.where(t.types == "Van", "Pedestrian", t.types)) for t in truths]
    relabelled = [FrameDetections(LidarDetections(d.lidar.boxes, d.lidar.scores,
                                                  np.where(d.lidar.types == "Van", "Pedestrian", d.lidar.types)),
                                  d.cameras) for d in dets]
    return people, relabelled, [ds.calib(f) for f in ids]


def test_the_lidar_class_wins_on_val_when_the_cameras_know_only_vehicles(frames):
    truths, dets, calibs = _as_people(frames)
    assert sum(int((t.types == "Pedestrian").sum()) for t in truths) > 0
    chosen, grid = choose_matched_class(truths, dets, calibs, RIG, FusionConfig())
    assert [r["matched_class"] for r in grid] == ["lidar", "camera", "score"]
    by = {r["matched_class"]: r for r in grid}
    assert chosen == "lidar" and by["lidar"]["fused_class_accuracy"] > by["camera"]["fused_class_accuracy"]
    assert by["lidar"]["disagreeing_pairs"] > 0
    conf = class_confusion(truths, dets, calibs, RIG, FusionConfig(matched_class="camera"))
    p = CLASSES.index("Pedestrian")
    cam, lidar, fused = conf.matrices["camera"], conf.matrices["lidar"], conf.matrices["fused"]
    assert cam[p, p] == 0 and cam[p, 0] > 0  # the camera calls every person a vehicle
    assert lidar[p, p] >= 0.95 * lidar[p].sum() > 0
    np.testing.assert_array_equal(fused, cam)  # the camera's rule takes the camera's class
    assert cam.sum() == lidar.sum() == conf.found <= conf.pairs
    assert conf.accuracy("lidar") > 95 > conf.accuracy("camera")
    rows = conf.rows()
    assert len(rows) == 9 and {r["guess"] for r in rows} == {"lidar", "camera", "fused"}
    assert sum(r["as_vehicle"] for r in rows if r["guess"] == "camera") == cam.sum()
