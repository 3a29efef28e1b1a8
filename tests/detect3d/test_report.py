"""roadside.detect3d.report: scores in and beyond a detector's field, cached predictions, speed, metrics JSON, Tables 4-5."""

import dataclasses
import json

import numpy as np
import pytest

from roadside.config import load_profile
from roadside.detect3d.pointpillars.data import frame_boxes
from roadside.detect3d.predict import pillars_prediction_dir
from roadside.detect3d.report import (
    TABLE5_COLUMNS,
    band_rows,
    baseline_results,
    busiest_frame,
    eq10_rows,
    pillar_statistics_rows,
    pillars_results,
    score_predictions,
    table4_rows,
    table5_rows,
    write_metrics,
    xy_range_of,
)
from roadside.detect3d.speed import time_detector
from roadside.detections.boxes3d import Detections3D
from roadside.kitti.dataset import KittiDataset
from roadside.kitti.labels import KittiLabels, write_labels
from roadside.paper import TABLE_5
from roadside.paths import results_paths
from tests.detect3d.conftest import small_profile, write_synthetic_kitti

FIGURES = ("ap3d_r40_iou07", "apbev_r40_iou07", "ap3d_r11_iou07", "ap3d_r40_iou05")
BANDS = {"0-30", "30-50", "50-100", "overall"}


@pytest.fixture(scope="module")
def kitti(tmp_path_factory):
    """Vehicles up to 40 m: 8 train frames (about 90 vehicles with returns), 2 test."""
    return write_synthetic_kitti(tmp_path_factory.mktemp("r3d"), {"train": 8, "val": 0, "test": 2}, seed=5)


def _perfect_predictions(root, split, out):
    ds = KittiDataset(root)
    for fid in ds.frame_ids(split):
        labels = ds.labels(fid, "velo")
        boxes = labels.lidar_boxes(ds.calib(fid).Tr_velo_to_cam)
        score = np.linspace(0.95, 0.6, len(boxes))
        (out / "label_velo").mkdir(parents=True, exist_ok=True)
        write_labels(out / "label_velo" / f"{fid}.txt",
                     KittiLabels.from_lidar_boxes(boxes, ds.calib(fid).Tr_velo_to_cam, labels.type, score=score))
    return out


def test_scores_in_coverage_and_over_the_whole_range(kitti, tmp_path):
    pred = _perfect_predictions(kitti, "train", tmp_path / "pred")
    cfg = load_profile("smoke").evaluate
    whole = score_predictions(kitti, pred, "train", cfg)
    assert set(whole) >= set(FIGURES) | {"recall", "num_gt", "xy_range"}
    assert all(set(whole[k]) == BANDS for k in FIGURES) and whole["xy_range"] is None
    assert whole["ap3d_r40_iou07"]["overall"] == 100.0 and whole["recall"]["overall"] == 100.0
    # the paper variant's half plane: what lies behind the LiDAR is ignored, not missed
    front = score_predictions(kitti, pred, "train", cfg, (0.0, -39.68, 69.12, 39.68))
    assert 0 < front["num_gt"]["overall"] < whole["num_gt"]["overall"]
    assert front["xy_range"] == [0.0, -39.68, 69.12, 39.68]
    with pytest.raises(ValueError, match="needs IoU thresholds 0.7 and 0.5"):
        score_predictions(kitti, pred, "train", dataclasses.replace(cfg, iou_thresholds=(0.7,)))


@pytest.fixture(scope="module")
def trained(kitti, tmp_path_factory):
    from roadside.detect3d.train import train

    profile = small_profile(epochs=1, batch_size=4)
    run = train(profile, "roadside360", kitti, tmp_path_factory.mktemp("run"), progress=False)
    return profile, run


def test_pillars_results_entry_and_its_prediction_cache(kitti, trained, monkeypatch):
    profile, run = trained
    entry = pillars_results(profile, "roadside360", kitti, run.model_path, run, speed_sweeps=2, progress=False)
    for key in FIGURES:
        assert set(entry[key]) == BANDS and set(entry["whole_100m"][key]) == BANDS
    assert entry["overall_over"] == "in_coverage" and entry["xy_range"] == [-12.8, -12.8, 12.8, 12.8]
    assert "ignored" in entry["region"]
    assert entry["epochs"] == 1 and entry["train_frames"] == 8 and entry["train_minutes"] >= 0
    assert entry["fps_cpu"] > 0 and set(entry["speed"]["stages_ms"]) == {"pillars", "network", "postprocess"}
    # the small test variant covers 25.6 m: vehicles out to 40 m count over 100 m, not in coverage
    assert entry["num_gt"]["overall"] < entry["whole_100m"]["num_gt"]["overall"]
    cache = pillars_prediction_dir(run.model_path, profile.detect3d.infer, "test", kitti)
    assert sorted(p.stem for p in (cache / "label_velo").glob("*.txt")) == KittiDataset(kitti).frame_ids("test")
    # a second call scores the cached files: the network does not run on the split again
    import roadside.detect3d.predict as r3d

    calls = []
    real = r3d.predict_split
    monkeypatch.setattr(r3d, "predict_split", lambda detect, *a, **k: real(
        lambda pts: calls.append(1) or detect(pts), *a, **k))
    again = pillars_results(profile, "roadside360", kitti, run.model_path, None, speed_sweeps=1, progress=False)
    assert calls == [] and again["ap3d_r40_iou07"] == entry["ap3d_r40_iou07"]
    assert again["epochs"] == 1  # from the checkpoint's record without a TrainResult
    other = dataclasses.replace(profile.detect3d.infer, score_threshold=0.3)
    assert pillars_prediction_dir(run.model_path, other, "test", kitti) != cache
    assert pillars_prediction_dir(run.model_path, profile.detect3d.infer, "test") != cache  # the data is in the key


def test_baseline_results_and_the_metrics_files(kitti, tmp_path):
    profile = load_profile("smoke")
    base = baseline_results(profile, kitti, tmp_path / "base", split="test", speed_sweeps=1, progress=False)
    assert base["xy_range"] == [-51.2, -51.2, 51.2, 51.2] and base["fps_cpu"] > 0
    assert base["ap3d_r40_iou07"]["overall"] is not None
    out = results_paths(tmp_path / "results", "smoke")
    path = write_metrics(out, "baseline3d", {"baseline3d": {**base, "nan": float("nan")}})
    assert path == tmp_path / "results" / "metrics" / "baseline3d.json"
    data = json.loads(path.read_text())
    assert data["baseline3d"]["nan"] is None and data["baseline3d"]["fps_cpu"] == base["fps_cpu"]


def test_time_detector_reports_stages_and_restores_threads():
    import torch

    class Stub:
        last_stage_ms: dict = {}

        def __call__(self, pts):
            self.last_stage_ms = {"a": 1.0, "b": 2.0}
            return Detections3D.empty()

    before = torch.get_num_threads()
    t = time_detector(Stub(), [np.zeros((5, 4))] * 3, warmup=1, threads=1)
    assert t["sweeps"] == 3 and t["fps"] > 0 and t["stages_ms"] == {"a": 1.0, "b": 2.0} and t["threads"] == 1
    assert torch.get_num_threads() == before
    assert "stages_ms" not in time_detector(lambda pts: Detections3D.empty(), [np.zeros((5, 4))], warmup=0)
    with pytest.raises(ValueError, match="at least one sweep"):
        time_detector(Stub(), [])


def _entry(ap: float, name: str = "cpu") -> dict:
    bands = {b: ap for b in BANDS}
    block = {k: dict(bands) for k in FIGURES} | {"recall": dict(bands), "num_gt": {b: 10 for b in BANDS}}
    return {**block, "whole_100m": {k: {b: ap / 2 for b in BANDS} for k in FIGURES} | {"recall": dict(bands)},
            "xy_range": [-51.2, -51.2, 51.2, 51.2], "fps_cpu": 9.5, "profile": name, "train_minutes": 50.0,
            "epochs": 10, "train_frames": 800, "train_steps": 2000, "speed": {"fps": 9.5, "ms": 105.0, "fps_best": 12.0, "threads": 1}}


def test_table4_rows_put_the_paper_beside_ours():
    rows = table4_rows({"roadside360": _entry(80.0), "paper": _entry(60.0)}, {**_entry(20.0), "profile": None})
    assert [r["detector"] for r in rows][:2] == ["PointPillars (roadside360)", "PointPillars (paper)"]
    assert rows[0]["AP3D R40 0.7"] == 80.0 and rows[0]["AP3D R40 0.7, 100 m"] == 40.0
    assert "60 % mAP" in rows[0]["paper"] and "62 FPS" in rows[0]["paper"] and rows[2]["paper"] == ""
    assert rows[0]["trained"] == "cpu budget: 2,000 steps (10 epochs x 800 frames), 50 min"
    assert rows[0]["AP3D 50-100 m"] == 80.0
    assert rows[2]["coverage"] == "x [-51.2, 51.2), y [-51.2, 51.2) m"


def test_table5_rows_come_from_the_configs():
    from roadside.detect3d.train import TrainResult

    run = TrainResult(run_dir=None, model_path=None, epochs_done=11, epochs=11, train_frames=800, train_minutes=50,
                      history=[], steps_done=2150, total_steps=2150)
    rows = table5_rows(load_profile("paper"), load_profile("cpu"), {"roadside360": run})
    assert all(set(r) == set(TABLE5_COLUMNS) for r in rows)
    pp = {r["parameter"]: r for r in rows if r["detector"] == "PointPillars"}
    assert pp["learning rate"]["paper (Table 5)"] == TABLE_5["PointPillars"]["lr"] == pp["learning rate"]["ours, paper profile"]
    assert pp["point cloud range [m]"]["ours, paper profile"] == TABLE_5["PointPillars"]["range_m"]
    assert pp["epochs"]["ours, paper profile"] == 80
    assert pp["epochs"]["ours, cpu profile, paper variant"] == "157 steps budget"
    assert pp["epochs"]["ours, cpu profile, roadside360 variant"].endswith("11 epochs, 2150 steps")
    yolo = {r["parameter"]: r for r in rows if r["detector"] == "YOLOv5"}
    assert yolo["epochs"]["paper (Table 5)"] == 300 and yolo["classes"]["ours, paper profile"] == 1


def test_pillar_statistics_measure_the_paper_floor(kitti):
    ds = KittiDataset(kitti)
    sweeps = [ds.points(f) for f in ds.frame_ids("train")[:2]]
    cfg = load_profile("paper").detect3d
    boxes = [frame_boxes(ds, f, 0).boxes for f in ds.frame_ids("train")[:2]]
    rows = {r["variant"]: r for r in pillar_statistics_rows(sweeps, {v: cfg.variant(v) for v in ("paper", "roadside360")},
                                                            boxes)}
    # the road lies at z = -3.17, below the paper's floor at -3: its returns are all cut
    assert rows["paper"]["below z floor %"] > 30 and rows["roadside360"]["below z floor %"] < 1
    # and the lowest 0.17 m of each vehicle with them (bumpers, wheels); roadside360 keeps all
    assert 0 < rows["paper"]["vehicle returns below floor %"] < 20
    assert rows["roadside360"]["vehicle returns below floor %"] == 0
    assert rows["paper"]["in x-y range %"] < rows["roadside360"]["in x-y range %"]
    assert rows["roadside360"]["grid (nx x ny)"] == "320 x 320"


def test_eq10_rows_busiest_frame_and_band_rows(kitti):
    d = Detections3D(np.array([[1.0, 2, -2.4, 4.5, 1.8, 1.5, 0.3]] * 3), np.array([0.9, 0.8, 0.7]),
                     np.array(["Car"] * 3))
    rows = eq10_rows(d, limit=2)
    assert len(rows) == 2 and rows[0]["ours (x, y, z, l, w, h, yaw)"][3:5] == (4.5, 1.8)
    assert rows[0]["Eq. (10) [x, y, z, w, l, h, theta, c, s]"] == (1.0, 2.0, -2.4, 1.8, 4.5, 1.5, 0.3, 0.0, 0.9)
    ds = KittiDataset(kitti)
    ids = ds.frame_ids("train")
    best = busiest_frame(ds, ids)
    assert len(frame_boxes(ds, best).boxes) == max(len(frame_boxes(ds, f).boxes) for f in ids)
    table = band_rows({"a": _entry(70.0)})
    assert {(r["figure"], r["region"]) for r in table} >= {("AP3D R40 IoU 0.7", "in coverage"),
                                                           ("AP3D R40 IoU 0.7", "whole 100 m")}
    assert set(table[0]) == {"detector", "figure", "region", "0-30 m", "30-50 m", "50-100 m", "overall"}
    assert xy_range_of((-51.2, -51.2, -3.57, 51.2, 51.2, 1.03)) == (-51.2, -51.2, 51.2, 51.2)


def test_prediction_folder_follows_the_arithmetic_auto_runs(tmp_path, monkeypatch):
    from roadside.config.detect3d import Infer3DConfig
    from roadside.detect3d import runtime

    model = tmp_path / "model.pt"
    model.write_bytes(b"weights")
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: True)
    native = pillars_prediction_dir(model, Infer3DConfig(), "test")
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: False)
    assert pillars_prediction_dir(model, Infer3DConfig(), "test") != native  # auto runs fp32 there
    fp32 = Infer3DConfig(bf16=False)
    emulated = pillars_prediction_dir(model, fp32, "test")
    monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: True)
    assert pillars_prediction_dir(model, fp32, "test") == emulated  # fp32 is fp32 on any CPU: one cache
