"""Detectors trained at a few placements: the placed profiles, the job locks shared by lanes, AP beside coverage."""

from __future__ import annotations

import dataclasses

import pytest

import roadside.placement_detectors as pd
from roadside.config import ConfigError, PlacementDetectorsConfig, load_profile
from roadside.kitti.dataset import KittiDataset


def test_a_placed_profile_moves_the_rig_and_the_lidar_range_together():
    base = load_profile("cpu")
    cfg = base.study.placement_detectors
    for h in (3.17, 5.0, 10.0):
        p = pd.placement_profile(base, h)
        lo, hi = p.detect3d.roadside360.point_cloud_range[2], p.detect3d.roadside360.point_cloud_range[5]
        assert p.rig.height_m == h
        # the floor stays 0.4 m below the road, the ceiling 4.2 m above it, at every height
        assert lo == pytest.approx(-h - 0.4) and hi == pytest.approx(-h + 4.2)
        assert p.detect3d.roadside360.point_cloud_range[:2] == base.detect3d.roadside360.point_cloud_range[:2]
        assert p.rig.camera.pitch_deg == base.rig.camera.pitch_deg and p.rig.lidar.channels == base.rig.lidar.channels
        assert (p.dataset.frames, p.dataset.num_scenarios) == (cfg.frames, cfg.num_scenarios)
        assert p.dataset.seed == base.dataset.seed and p.traffic == base.traffic  # the same traffic at every height
        assert p.detect3d.train.steps.roadside360 == cfg.lidar_steps and p.detect2d.train.epochs == cfg.camera_epochs
    # at the profile's own height the variant is the profile's
    assert pd.placement_profile(base, base.rig.height_m).detect3d.roadside360 == base.detect3d.roadside360


def test_each_height_has_its_own_dataset_folder_and_jobs_list_the_lidar_first():
    base = load_profile("smoke")
    heights = base.study.placement_detectors.heights_m
    folders = {pd.placement_data_dir(base, h) for h in heights}
    assert len(folders) == len(heights)
    assert all(f.name.startswith(f"smoke-placement-h{h:g}_p") for f, h in zip(sorted(folders), sorted(heights)))
    jobs = pd.placement_jobs(base)
    assert [j.detector for j in jobs] == ["lidar"] * len(heights) + ["camera"] * len(heights)
    assert jobs[0].key == f"h{heights[0]:g}_lidar"


@pytest.mark.parametrize("field, value", [("heights_m", (3.17, 3.17)), ("heights_m", (0.1,)), ("lidar_steps", 0),
                                          ("camera_epochs", 0), ("test_scenarios", 0), ("frames", 2)])
def test_config_values_out_of_range_are_refused(field, value):
    with pytest.raises(ConfigError, match=field.split("_")[0]):
        PlacementDetectorsConfig(**{field: value})


@pytest.mark.slow
def test_a_lane_trains_the_jobs_no_other_lane_holds(tmp_path, monkeypatch, hold_lock):
    monkeypatch.setattr(pd, "DATA_DIR", tmp_path / "data")
    base = load_profile("smoke")
    base = dataclasses.replace(base, study=dataclasses.replace(
        base.study, placement_detectors=dataclasses.replace(base.study.placement_detectors, heights_m=(3.17, 7.0))))
    jobs = [pd.PlacementJob(3.17, "lidar"), pd.PlacementJob(7.0, "lidar")]
    locks = tmp_path / "locks"
    locks.mkdir()
    holder = hold_lock(locks / f"{jobs[1].key}.lock")  # another lane is on the 7 m job
    try:
        done = pd.train_lane(base, locks, threads=1, jobs=jobs, progress=False)
    finally:
        holder.kill()
        holder.wait()
    assert done == [jobs[0]]
    data = pd.placement_data_dir(base, 3.17)
    assert KittiDataset(data).frame_ids("test")  # the placement's dataset was recorded under the patched folder
    assert not pd.placement_data_dir(base, 7.0).exists()  # the held job was left alone
    result = pd.job_run(base, jobs[0], threads=1, progress=False)  # finished: returned at once
    assert result.steps_done == base.study.placement_detectors.lidar_steps
    assert (result.run_dir / "model.pt").is_file()


def _score(height, ap05, ap07, ap50):
    bands = ("0-30", "30-50", "50-100")
    return {"height_m": height, "placement": f"h{height:g}_p10_640x480_c64", "lidar_steps": 8, "camera_epochs": 1,
            "lidar": {"ap3d_r40_iou07": dict(zip(bands, ap07)), "apbev_r40_iou07": dict(zip(bands, ap07)),
                      "ap3d_r40_iou05": dict(zip(bands, ap05)), "apbev_r40_iou05": dict(zip(bands, ap05)),
                      "num_gt": {"0-30": 300, "30-50": 80, "50-100": 3}},
            "camera": {"ap50": ap50}}


def test_ap_rows_pair_each_band_with_the_same_rigs_coverage():
    scores = [_score(3.17, (80.0, 40.0, 2.0), (60.0, 20.0, 0.0), 70.0), _score(10.0, (90.0, 60.0, 10.0),
                                                                           (70.0, 30.0, 1.0), 50.0)]
    coverage = [{"placement": s["placement"], "band": b, "share_lidar": v, "share_camera": 0.5, "share_either": v,
                 "share_both": 0.4}
                for s, vals in zip(scores, ((0.95, 0.6, 0.1), (0.99, 0.8, 0.3)))
                for b, v in zip(("0-30m", "30-50m", "50-100m"), vals)]
    coverage.append({"placement": "h99_p10_640x480_c64", "band": "0-30m", "share_lidar": 1.0, "share_camera": 1.0,
                     "share_either": 1.0, "share_both": 1.0})  # a rig nobody trained: no row
    rows = pd.ap_coverage_rows(scores, coverage)  # 50-100 m: 3 test vehicles in the field, no row
    assert [(r["height_m"], r["band"]) for r in rows] == [(h, b) for h in (3.17, 10.0) for b in ("0-30", "30-50")]
    assert rows[3]["share_lidar"] == 80.0 and rows[3]["ap3d_r40_iou05"] == 60.0 and rows[3]["camera_ap50"] == 50.0
    assert len(pd.ap_coverage_rows(scores, coverage, min_vehicles=1)) == 6
    corr = pd.coverage_correlation(rows, "share_lidar", "ap3d_r40_iou05")
    assert corr["points"] == 4 and corr["pearson_r"] > 0.9 and corr["spearman_rho"] == pytest.approx(1.0)
    assert pd.coverage_correlation(rows[:2], "share_lidar", "ap3d_r40_iou05")["pearson_r"] is None  # too few points


def test_correlation_rows_pool_the_bands_and_keep_each_band_apart():
    lidar = [{"band": b, "height_m": h, "share_lidar": s + off, "ap3d_r40_iou05": a + off, "ap3d_r40_iou07": a / 2 + off,
              "apbev_r40_iou07": a - 5 + off}
             for b, off in (("0-30", 0.0), ("30-50", -30.0)) for h, s, a in ((3.17, 90, 80), (5, 92, 85), (7, 95, 84))]
    camera = [{"height_m": h, "share_camera": s, "camera_ap50": a} for h, s, a in ((3.17, 40, 50), (5, 50, 55), (7, 60, 52))]
    rows = pd.correlation_rows(lidar, camera)
    assert [(r["detector"], r["band"], r["metric"]) for r in rows] == [
        ("PointPillars", "every band", "ap3d_r40_iou05"), ("PointPillars", "0-30", "ap3d_r40_iou05"),
        ("PointPillars", "30-50", "ap3d_r40_iou05"), ("PointPillars", "every band", "ap3d_r40_iou07"),
        ("PointPillars", "0-30", "ap3d_r40_iou07"), ("PointPillars", "30-50", "ap3d_r40_iou07"),
        ("PointPillars", "every band", "apbev_r40_iou07"), ("PointPillars", "0-30", "apbev_r40_iou07"),
        ("PointPillars", "30-50", "apbev_r40_iou07"), ("YOLO", "all", "camera_ap50")]
    # pooled over bands the distance makes the correlation look strong; within a band it is the rig alone
    assert rows[0]["points"] == 6 and rows[0]["pearson_r"] > 0.95
    assert rows[1]["points"] == 3 and rows[1]["spearman_rho"] == pytest.approx(0.5)
    assert rows[-1]["points"] == 3 and rows[-1]["spearman_rho"] == pytest.approx(0.5)


def test_the_cli_refuses_a_bad_study_value_in_one_line_before_any_work(tmp_path, capsys):
    from roadside.cli import main

    bad = tmp_path / "bad.yaml"
    bad.write_text("study:\n  placement_detectors:\n    lidar_steps: 0\n")
    assert main(["study", "placement-detectors", "--profile", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "study.placement_detectors.lidar_steps: must be in [1, 10000000]" in err[0]
