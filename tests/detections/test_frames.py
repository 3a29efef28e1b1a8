import numpy as np
import pytest

from roadside.detect2d.predict import write_predictions as write_2d
from roadside.detections.frames import CameraDetections, LidarDetections, read_frame_detections
from roadside.kitti.errors import KittiFormatError
from roadside.kitti.labels import KittiLabels, write_labels
from tests.fusion.helpers import CALIB, box_on_arm


def test_reads_the_detectors_prediction_files(tmp_path):
    # camera 2's file as the 2D detector writes it: Eq. (8) rows, KITTI's "no 3D" markers in the 3D columns
    rows = np.array([[330.0, 240.0, 40.0, 30.0, 0.0, 0.87], [100.0, 220.0, 20.0, 16.0, 0.0, 0.41]])
    for k in range(4):
        write_2d(tmp_path, k, "000005", rows if k == 2 else np.zeros((0, 6)), ["vehicle"])
    boxes = np.stack([box_on_arm(2, 20.0, -1.75), box_on_arm(0, 35.0, 1.75)])
    (tmp_path / "lidar" / "label_velo").mkdir(parents=True)
    write_labels(tmp_path / "lidar" / "label_velo" / "000005.txt",
                 KittiLabels.from_lidar_boxes(boxes, CALIB.Tr_velo_to_cam, ["Car", "Van"], score=[0.9, 0.3]))
    [frame] = read_frame_detections(tmp_path, ["000005"], CALIB.Tr_velo_to_cam, 4, lidar_root=tmp_path / "lidar")
    np.testing.assert_allclose(frame.lidar.boxes, boxes, atol=0.01)  # two decimals in the file
    assert frame.lidar.types.tolist() == ["Car", "Van"] and frame.lidar.scores.tolist() == [0.9, 0.3]
    assert [len(c) for c in frame.cameras] == [0, 0, 2, 0]
    np.testing.assert_allclose(frame.cameras[2].bbox, [[310, 225, 350, 255], [90, 212, 110, 228]])
    np.testing.assert_allclose(frame.cameras[2].scores, [0.87, 0.41])


def test_missing_files_are_errors_unless_asked(tmp_path):
    (tmp_path / "label_velo").mkdir()
    with pytest.raises(KittiFormatError, match="does not exist"):
        read_frame_detections(tmp_path, ["000001"], CALIB.Tr_velo_to_cam, 4)
    [frame] = read_frame_detections(tmp_path, ["000001"], CALIB.Tr_velo_to_cam, 4, missing="empty")
    assert len(frame.lidar) == 0 and all(len(c) == 0 for c in frame.cameras)


def test_shapes_are_checked_and_foreign_detections_adapted():
    with pytest.raises(ValueError, match="2 boxes but scores"):
        LidarDetections(np.zeros((2, 7)), np.zeros(3), np.array(["Car", "Car"]))
    with pytest.raises(ValueError, match="class ids"):
        CameraDetections.from_eq8(np.array([[1.0, 1, 1, 1, 3, 0.5]]), ["vehicle"])

    class Detections3D:  # the shape of roadside.detect3d' output
        boxes = [[1.0, 2, -2.4, 4, 2, 1.5, 0]]
        scores = [0.7]
        types = ["Car"]

    d = LidarDetections.of(Detections3D())
    assert d.boxes.shape == (1, 7) and d.scores.dtype == np.float64
