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
