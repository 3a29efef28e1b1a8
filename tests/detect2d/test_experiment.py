"""The profile's detector and Table 3 end to end on the tiny dataset: trained once, then reused."""

import dataclasses
import json

import pytest

from roadside.config.detect2d import CompareConfig
from roadside.detect2d.experiment import TABLE3_COLUMNS, detector_report, family, table3, table3_configs
from roadside.detect2d.train import profile_run_dir
from tests.detect2d.conftest import TINY

pytestmark = pytest.mark.slow


@pytest.fixture()
def isolated_build(tmp_path, monkeypatch):
    """Run and view folders under tmp (the keyed defaults would land in the repository's build/)."""
    import roadside.detect2d.dataset as dataset
    import roadside.detect2d.train as train

    monkeypatch.setattr(dataset, "BUILD_DIR", tmp_path / "build")
    monkeypatch.setattr(train, "BUILD_DIR", tmp_path / "build")
    return tmp_path / "build"


def test_detector_report_writes_the_metrics_and_reuses_the_run(tiny_dataset, tmp_path, isolated_build):
    cfg = dataclasses.replace(TINY, train=dataclasses.replace(TINY.train, epochs=1))
    report = detector_report(cfg, tiny_dataset, tmp_path / "metrics", "tiny", speed_repeats=1, progress=False)
    m = json.loads(report.metrics_path.read_text())
    for key in ("ap50", "ap50_95", "kitti_ap_r40", "fps_cpu_per_image", "fps_cpu_4cams", "profile", "epochs",
                "train_images", "val_images", "train_minutes"):
        assert key in m
    assert m["profile"] == "tiny" and m["epochs"] == 1 and (m["train_images"], m["val_images"]) == (24, 8)
    assert set(m["kitti_ap_r40"]) == {"easy", "moderate", "hard"} and m["fps_cpu_4cams"] > 0
    assert report.result.run_dir == profile_run_dir(cfg, tiny_dataset)
    assert str(report.result.run_dir).startswith(str(isolated_build))
    curve = report.result.curve.stat().st_mtime_ns
    files = sorted(report.pred_dir.rglob("*.txt"))
    again = detector_report(cfg, tiny_dataset, tmp_path / "metrics2", "tiny", speed_repeats=1, progress=False)
    assert again.result.curve.stat().st_mtime_ns == curve  # finished run returned, not trained again
    assert again.pred_dir == report.pred_dir and sorted(again.pred_dir.rglob("*.txt")) == files
    scored = json.loads(again.metrics_path.read_text())
    assert (scored["ap50"], scored["kitti_ap_r40"]) == (m["ap50"], m["kitti_ap_r40"])


def test_table3_rows_share_the_profile_run_when_the_budget_matches(tiny_dataset, tmp_path, isolated_build):
    cfg = dataclasses.replace(TINY, train=dataclasses.replace(TINY.train, epochs=1),
                              compare=CompareConfig(models=("yolov5n", "yolov8n"), epochs=1))
    assert table3_configs(cfg)[0] == cfg
    rows = table3(cfg, tiny_dataset, tmp_path / "tables", speed_repeats=1, progress=False)
    assert [r["model"] for r in rows] == ["yolov5n", "yolov8n"]
    assert rows[0]["run_dir"] == str(profile_run_dir(cfg, tiny_dataset)) != rows[1]["run_dir"]
    assert rows[0]["parameters_M"] < rows[1]["parameters_M"] and all(r["epochs"] == 1 for r in rows)
    csv = (tmp_path / "tables" / "table3_detectors.csv").read_text().splitlines()
    assert csv[0].split(",") == list(TABLE3_COLUMNS) and len(csv) == 3
    assert "1 epochs each" in (tmp_path / "tables" / "table3_detectors.md").read_text()
    assert family("yolov8n") == "YOLOv8"
