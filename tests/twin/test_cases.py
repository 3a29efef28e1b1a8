import numpy as np
import pytest

from roadside.config.fusion import FusionConfig
from roadside.detections.frames import CameraDetections, FrameDetections, LidarDetections
from roadside.twin.cases import choose_figure5_frame, find_cases


def test_case_finder_on_constructed_detections(frames):
    ds, ids, truths, dets, geoms, _ = frames
    f = 0
    truth, geom = truths[f], geoms[f]
    seen = np.flatnonzero((truth.camera_rows >= 0).any(axis=0) & (truth.lidar_points > 0))
    assert len(seen) >= 2
    a, b = seen[0], seen[1]
    ka, kb = (int(np.flatnonzero(truth.camera_rows[:, i] >= 0)[0]) for i in (a, b))
    from roadside.geometry import transform_boxes

    lidar_boxes = transform_boxes(truth.boxes, np.linalg.inv(geom.lidar_to_world))
    # LiDAR finds everything but object a; camera kb sees everything but object b; other cameras see all
    keep = np.ones(len(truth), dtype=bool)
    keep[a] = False
    lidar = LidarDetections(lidar_boxes[keep], np.full(keep.sum(), 0.9), np.full(keep.sum(), "Car"))
    cams = []
    for k in range(4):
        rows = np.flatnonzero(truth.camera_rows[k] >= 0)
        if k == kb:
            rows = rows[rows != b]
        cams.append(CameraDetections(truth.camera_bbox[k, rows], np.full(len(rows), 0.9), np.full(len(rows), "vehicle")))
    cases = find_cases([truth], [FrameDetections(lidar, tuple(cams))], [geom], FusionConfig(), min_box_px=0.0)
    assert any(c.object == a and c.camera == ka for c in cases["lidar_miss"])
    assert all(c.object == a for c in cases["lidar_miss"])
    assert any(c.object == b and c.camera == kb for c in cases["camera_miss"])
    assert all((c.object, c.camera) == (b, kb) or truth.camera_rows[c.camera, c.object] < 0 for c in cases["camera_miss"])
    # perfect detectors: no case at all
    full = LidarDetections(lidar_boxes, np.full(len(truth), 0.9), np.full(len(truth), "Car"))
    allcams = tuple(CameraDetections(truth.camera_bbox[k, truth.camera_rows[k] >= 0], np.full(int((truth.camera_rows[k] >= 0).sum()), 0.9),
                                     np.full(int((truth.camera_rows[k] >= 0).sum()), "vehicle")) for k in range(4))
    none = find_cases([truth], [FrameDetections(full, allcams)], [geom], FusionConfig(), min_box_px=0.0)
    assert none["lidar_miss"] == [] and all(truth.camera_rows[c.camera, c.object] < 0 for c in none["camera_miss"])


def test_choose_figure5_frame_prefers_the_paper_counts(frames):
    *_, states = frames
    i = choose_figure5_frame(states, target=(len(states[2]), states[2].count("matched"), states[2].count("camera"),
                                             states[2].count("lidar")))
    assert [len(states[i]), states[i].counts()] == [len(states[2]), states[2].counts()]
    with pytest.raises(ValueError):
        choose_figure5_frame([])
