import pytest

from roadside.config import load_profile
from roadside.training import LANES, lane_threads, last_status, run_lane, train_all


def test_lanes_split_the_cores():
    assert lane_threads(2) == 1 and lane_threads(8) == 4 and lane_threads(3) == 1
    assert lane_threads(1, lanes=len(LANES)) == 1


def test_last_status_takes_the_last_redrawn_line(tmp_path):
    log = tmp_path / "train-camera.log"
    assert last_status(log) == "(no output yet)"
    log.write_bytes(b"boot\n\x1b[K 3/15  10%\r\x1b[K 3/15  55%\r\n\n")
    assert last_status(log) == "3/15  55%"
    log.write_bytes(b"x" * 20000 + b"\ndone")
    assert last_status(log) == "done"


def test_unknown_lane_is_refused(tmp_path):
    with pytest.raises(ValueError, match="lane must be one of"):
        run_lane("radar", load_profile("smoke"), tmp_path)


def test_a_failing_lane_fails_the_stage_and_names_its_log(tmp_path, capsys):
    # a profile that does not exist: both child processes exit with the CLI's config error (2)
    status = train_all(str(tmp_path / "missing.yaml"), tmp_path / "data", tmp_path / "logs", cores=2, poll_s=0.2)
    assert status == 2
    err = capsys.readouterr().err
    assert "lane failed (exit 2)" in err and "train-camera.log" in err
    assert "missing.yaml" in (tmp_path / "logs" / "train-camera.log").read_text()


def test_the_lidar_lane_trains_the_profiles_variants_in_order(tmp_path, monkeypatch):
    import dataclasses

    import roadside.training as training
    from tests.detect3d.conftest import small_profile, write_synthetic_kitti

    data = write_synthetic_kitti(tmp_path / "kitti", {"train": 2, "val": 0, "test": 0})
    from roadside.config.detect3d import Range100Variant

    base = small_profile(epochs=1)
    small = Range100Variant(point_cloud_range=(-25.6, -25.6, -3.57, 25.6, 25.6, 1.03), max_pillars=3000,
                            max_pillars_infer=6000, pfn_channels=32, backbone=base.detect3d.roadside360.backbone)
    profile = dataclasses.replace(base, detect3d=dataclasses.replace(base.detect3d, range100=small,
                                                                     trained=("roadside360", "range100")))
    monkeypatch.setattr(training, "ensure_trained", lambda p, v, d: _tiny(p, v, d, tmp_path))  # runs under tmp_path
    runs = training.lidar_lane(profile, data)
    assert [r.name for r in runs] == ["roadside360", "range100"] and all(r.lane == "lidar" for r in runs)
    assert [r.name for r in training.lidar_lane(profile, data, variants=("range100",))] == ["range100"]


def _tiny(profile, variant, data, root):
    from roadside.detect3d.train import train

    return train(profile, variant, data, root / variant, progress=False)
