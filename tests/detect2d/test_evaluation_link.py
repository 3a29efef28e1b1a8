"""Prediction files of the 2D detector are what roadside.evaluate scores."""

import math

import numpy as np
import pytest

from roadside.detect2d.predict import Detector, eq8_rows, predict_dataset, write_predictions
from roadside.evaluate.evaluator import evaluate_dataset
from roadside.kitti.dataset import KittiDataset
from tests.detect2d.fixtures import write_tiny_dataset


def test_ground_truth_written_as_predictions_scores_100(tmp_path):
    # 30 full-size frames: KITTI's R40 needs >= 40 counted objects per level to reach all 40 recall positions.
    data = write_tiny_dataset(tmp_path / "ds", {"train": 1, "val": 1, "test": 30}, cameras=2, width=640, height=480)
    ds = KittiDataset(data)
    for frame_id in ds.frame_ids("test"):
        for k in range(2):
            gt = ds.labels(frame_id, k)
            write_predictions(tmp_path / "pred", k, frame_id, eq8_rows(gt.bbox, np.ones(len(gt)), np.zeros(len(gt))),
                              ["vehicle"])
    for k in range(2):
        ev = evaluate_dataset(data, tmp_path / "pred", "test", "2d", camera=k)
        assert ev.classes == ("vehicle",)
        coco = dict(ev.coco)["vehicle"]
        assert coco.ap50 == pytest.approx(100) and coco.ap50_95 == pytest.approx(100)
        levels = [v for v in ev.results[0].ap_r40().values() if not math.isnan(v)]
        assert levels and all(v == pytest.approx(100) for v in levels)


def test_shifted_boxes_score_lower(tiny_dataset, tmp_path):
    ds = KittiDataset(tiny_dataset)
    for frame_id in ds.frame_ids("test"):
        gt = ds.labels(frame_id, 0)
        rows = eq8_rows(gt.bbox, np.ones(len(gt)), np.zeros(len(gt)))
        rows[:, 0] += rows[:, 2] * 0.4  # IoU 0.43 with its ground truth: a miss at IoU 0.5
        write_predictions(tmp_path, 0, frame_id, rows, ["vehicle"])
    coco = dict(evaluate_dataset(tiny_dataset, tmp_path, "test", "2d", camera=0).coco)["vehicle"]
    assert coco.ap50 < 1


@pytest.mark.slow
def test_trained_detector_predictions_are_scored(tiny_run, tiny_dataset, tmp_path):
    from tests.detect2d.conftest import TINY

    det = Detector.from_weights(tiny_run.weights, TINY.infer)
    assert predict_dataset(det, tiny_dataset, "test", tmp_path, progress=False) == 2
    ev = evaluate_dataset(tiny_dataset, tmp_path, "test", "2d", camera=1)
    coco = dict(ev.coco)["vehicle"]
    assert 0 <= coco.ap50 <= 100 and 0 <= coco.ap50_95 <= coco.ap50
