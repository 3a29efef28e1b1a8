import numpy as np

from roadside.config import RigConfig
from roadside.detections.boxes3d import Detections3D, write_predictions
from roadside.kitti.calib import calib_from_rig
from roadside.kitti.labels import read_labels


def test_prediction_files_round_trip_through_read_labels(tmp_path):
    calib = calib_from_rig(RigConfig())
    boxes = np.array([[12.3, -4.56, -2.42, 4.5, 1.8, 1.5, 0.3], [-30.1, 20.2, -1.57, 12.0, 2.5, 3.2, -2.8]])
    det = Detections3D(boxes=boxes, scores=np.array([0.91234, 0.5]), types=np.array(["Car", "Bus"]))
    write_predictions(tmp_path / "000000.txt", det, calib.Tr_velo_to_cam)
    lines = (tmp_path / "000000.txt").read_text().splitlines()
    assert len(lines) == 2 and all(len(line.split()) == 16 for line in lines)
    back = read_labels(tmp_path / "000000.txt", with_score=True)
    assert back.type.tolist() == ["Car", "Bus"] and np.all(back.bbox == 0)  # label_velo form
    np.testing.assert_allclose(back.score, [0.9123, 0.5])
    np.testing.assert_allclose(back.lidar_boxes(calib.Tr_velo_to_cam), boxes, atol=0.006)
    rows = det.eq10()  # [x, y, z, w, l, h, theta, c, s]
    np.testing.assert_allclose(rows[:, [3, 4]], boxes[:, [4, 3]])
    assert rows[:, 7].tolist() == [0, 0] and rows[:, 8].tolist() == [0.91234, 0.5]


def test_empty_detections_write_an_empty_file(tmp_path):
    write_predictions(tmp_path / "x.txt", Detections3D.empty(), calib_from_rig(RigConfig()).Tr_velo_to_cam)
    assert (tmp_path / "x.txt").read_text() == "" and len(read_labels(tmp_path / "x.txt", with_score=True)) == 0
