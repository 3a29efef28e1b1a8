"""Held-out scoring of the camera detector: all cameras together, AP by box height, the metrics file."""

import math

import numpy as np
import pytest

from roadside.config.detect2d import Detect2DConfig, Infer2DConfig
from roadside.detect2d.predict import eq8_rows, write_predictions
from roadside.detect2d.report import (
    HEIGHT_BANDS_PX,
    ap_by_height,
    evaluate_cameras,
    prediction_dir,
    showcase_frame,
)
from roadside.kitti.dataset import KittiDataset
from roadside.kitti.labels import KittiLabels, write_labels
from tests.detect2d.fixtures import write_tiny_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    # 640x480 images with boxes 15-45 % of the image: enough objects (> 40 per level) for KITTI's R40
    return write_tiny_dataset(tmp_path_factory.mktemp("ds") / "d", {"train": 1, "val": 1, "test": 12}, cameras=4,
                              width=640, height=480)


def _write_truth_as_predictions(data, pred, shift=lambda gt, rows: rows):
    ds = KittiDataset(data)
    for fid in ds.frame_ids("test"):
        for k in range(4):
            gt = ds.labels(fid, k)
            rows = eq8_rows(gt.bbox, np.linspace(1, 0.5, len(gt)), np.zeros(len(gt)))
            write_predictions(pred, k, fid, shift(gt, rows), ["vehicle"])


def test_truth_as_predictions_scores_100_over_all_cameras(dataset, tmp_path):
    _write_truth_as_predictions(dataset, tmp_path / "pred")
    ev = evaluate_cameras(dataset, tmp_path / "pred", "test")
    assert ev.num_frames == 12 * 4 and ev.source["cameras"] == [0, 1, 2, 3]
    assert ev.coco_ap50 == pytest.approx(100) and ev.coco_ap50_95 == pytest.approx(100)
    assert all(v == pytest.approx(100) for v in ev.ap_r40().values() if not math.isnan(v))


def test_a_camera_left_out_of_the_predictions_costs_its_share(dataset, tmp_path):
    ds = KittiDataset(dataset)
    n = {k: 0 for k in range(4)}
    for fid in ds.frame_ids("test"):
        for k in range(4):
            gt = ds.labels(fid, k)
            n[k] += len(gt)
            rows = eq8_rows(gt.bbox, np.ones(len(gt)), np.zeros(len(gt)))
            write_predictions(tmp_path / "pred", k, fid, rows if k != 3 else rows[:0], ["vehicle"])
    ev = evaluate_cameras(dataset, tmp_path / "pred", "test")
    recall = 1 - n[3] / sum(n.values())
    assert ev.coco_ap50 == pytest.approx(100 * np.ceil(recall * 100 - 1e-9) / 101, abs=1.0)
    only = evaluate_cameras(dataset, tmp_path / "pred", "test", cameras=(0, 1, 2))
    assert only.coco_ap50 == pytest.approx(100)


def test_ap_by_height_counts_each_band_and_blames_only_the_band_missed(tmp_path):
    data = write_tiny_dataset(tmp_path / "ds", {"train": 1, "val": 1, "test": 6}, cameras=4, width=640, height=480)
    ds = KittiDataset(data)
    # give every image one small (8 px) and one mid-size (30 px) vehicle beside its large ones
    for fid in ds.frame_ids("test"):
        for k in range(4):
            lab = ds.labels(fid, k)
            extra = np.array([[100.0, 300.0, 140.0, 330.0], [10.0, 10.0, 20.0, 18.0]])  # the small one scores last
            both = KittiLabels(type=np.r_[lab.type, ["Car", "Van"]], truncated=np.r_[lab.truncated, [0, 0]],
                               occluded=np.r_[lab.occluded, [0, 0]], alpha=np.r_[lab.alpha, [0, 0]],
                               bbox=np.r_[lab.bbox, extra], dimensions=np.r_[lab.dimensions, np.ones((2, 3))],
                               location=np.r_[lab.location, np.zeros((2, 3))], rotation_y=np.r_[lab.rotation_y, [0, 0]])
            write_labels(data / "training" / f"label_{k}" / f"{fid}.txt", both)

    def miss_small(gt, rows):
        h = gt.bbox[:, 3] - gt.bbox[:, 1]
        rows = rows.copy()
        rows[h < 10, 0] += 30  # the small ones are shifted far off: missed, and false positives
        return rows

    _write_truth_as_predictions(data, tmp_path / "pred", miss_small)
    rows = ap_by_height(data, tmp_path / "pred", "test", Detect2DConfig())
    assert [r["band"] for r in rows] == ["0-10 px", "10-25 px", "25-40 px", ">= 40 px"]
    total = sum(len(ds.labels(f, k)) for f in ds.frame_ids("test") for k in range(4))
    assert sum(r["num_gt"] for r in rows) == total and rows[0]["num_gt"] == 24
    assert rows[0]["ap50"] < 5 and rows[0]["max_recall50"] == pytest.approx(0)
    assert rows[1]["num_gt"] == 0 and math.isnan(rows[1]["ap50"])  # no vehicle of 10-25 px: no AP, not 0
    assert rows[2]["num_gt"] == 24 and rows[3]["num_gt"] > 0
    # the other bands are whole: the displaced small boxes score below every true detection here
    assert rows[2]["ap50"] == pytest.approx(100) and rows[3]["ap50"] == pytest.approx(100)
    assert len(rows) == len(HEIGHT_BANDS_PX)


def test_ap50_by_class_counts_tall_boxes_of_each_class_and_only_detections_of_that_class(tmp_path):
    from roadside.detect2d.report import ap50_by_class

    data = write_tiny_dataset(tmp_path / "ds", {"train": 1, "val": 1, "test": 4}, cameras=4, width=640, height=480)
    ds = KittiDataset(data)
    names = ["vehicle", "Pedestrian", "Cyclist"]
    for fid in ds.frame_ids("test"):
        for k in range(4):
            lab = ds.labels(fid, k)
            # a tall person (60 px), a short one (12 px, crowd for the 25 px AP) and a cyclist, beside the vehicles
            extra = np.array([[500.0, 300.0, 520.0, 360.0], [600.0, 20.0, 606.0, 32.0], [400.0, 350.0, 440.0, 400.0]])
            n = len(lab)
            both = KittiLabels(type=np.r_[lab.type, ["Pedestrian", "Pedestrian", "Cyclist"]],
                               truncated=np.r_[lab.truncated, [0, 0, 0]], occluded=np.r_[lab.occluded, [0, 0, 0]],
                               alpha=np.r_[lab.alpha, [0, 0, 0]], bbox=np.r_[lab.bbox, extra],
                               dimensions=np.r_[lab.dimensions, np.ones((3, 3))],
                               location=np.r_[lab.location, np.zeros((3, 3))], rotation_y=np.r_[lab.rotation_y, [0, 0, 0]])
            write_labels(data / "training" / f"label_{k}" / f"{fid}.txt", both)
            cls = np.r_[np.zeros(n), [1, 1, 1]]  # the cyclist is called a pedestrian
            rows = eq8_rows(both.bbox, np.r_[np.linspace(0.9, 0.5, n), [0.7, 0.6, 0.95]], cls)  # the wrong one first
            write_predictions(tmp_path / "pred", k, fid, rows, names)
    out = ap50_by_class(data, tmp_path / "pred", "test", (0, 1, 2, 3), names, 25.0)
    assert out["vehicle"]["ap50"] == pytest.approx(100)
    assert out["Pedestrian"]["num_gt"] == 16  # the short ones are not counted
    assert 40 < out["Pedestrian"]["ap50"] < 60  # the cyclist called a pedestrian, ranked first, is a false positive
    assert out["Cyclist"] == {"ap50": 0.0, "num_gt": 16}  # never claimed: none found


def test_showcase_frame_has_small_and_occluded_vehicles(tmp_path):
    data = write_tiny_dataset(tmp_path / "ds", {"train": 1, "val": 1, "test": 3}, cameras=2, width=640, height=480)
    ds = KittiDataset(data)
    fid = ds.frame_ids("test")[1]
    lab = ds.labels(fid, 1)
    occluded = np.r_[np.ones(1, int), lab.occluded[1:]]
    bbox = lab.bbox.copy()
    bbox[-1] = [300, 200, 306, 210]
    write_labels(data / "training" / "label_1" / f"{fid}.txt",
                 KittiLabels(type=lab.type, truncated=lab.truncated, occluded=occluded, alpha=lab.alpha, bbox=bbox,
                             dimensions=lab.dimensions, location=lab.location, rotation_y=lab.rotation_y))
    assert showcase_frame(data, "test", cameras=(0, 1)) == fid


def test_prediction_folder_follows_weights_and_settings(tmp_path):
    w = tmp_path / "a.pt"
    w.write_bytes(b"one")
    a = prediction_dir(tmp_path, w, Infer2DConfig(), "test")
    assert a.parent == tmp_path / "pred" and a.name.startswith("test-")
    assert prediction_dir(tmp_path, w, Infer2DConfig(imgsz=320), "test") != a
    w.write_bytes(b"two")
    assert prediction_dir(tmp_path, w, Infer2DConfig(), "test") != a
    b = prediction_dir(tmp_path, w, Infer2DConfig(), "test")
    for name in ("d1", "d2"):  # the same weights on two datasets: two caches
        (tmp_path / name).mkdir()
        (tmp_path / name / "manifest.json").write_text(name)
    on1 = prediction_dir(tmp_path, w, Infer2DConfig(), "test", data_root=tmp_path / "d1")
    assert on1 != b and on1 != prediction_dir(tmp_path, w, Infer2DConfig(), "test", data_root=tmp_path / "d2")


def test_prediction_folder_follows_the_arithmetic_auto_runs_and_the_int8_recipe(tmp_path, monkeypatch):
    import dataclasses

    from roadside.config import detect2d as config2d
    from roadside.detect2d import runtime

    w = tmp_path / "a.pt"
    w.write_bytes(b"one")
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: True)
    native = prediction_dir(tmp_path, w, Infer2DConfig(), "test")
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: False)
    assert prediction_dir(tmp_path, w, Infer2DConfig(), "test") != native  # auto is fp32 there: other predictions
    named = Infer2DConfig(precision="fp32")
    emulated = prediction_dir(tmp_path, w, named, "test")
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: True)
    assert prediction_dir(tmp_path, w, named, "test") == emulated  # a named precision: one cache on any CPU
    int8 = Infer2DConfig(backend="openvino", precision="int8")
    now = prediction_dir(tmp_path, w, int8, "test")
    monkeypatch.setattr(config2d, "INT8_RECIPE", config2d.INT8_RECIPE - 1)
    assert prediction_dir(tmp_path, w, dataclasses.replace(int8), "test") != now  # an older recipe's are not reused
