import json

import numpy as np

from roadside.cli import main
from roadside.detections.state import read_states, write_states
from tests.track.helpers import DT, frame


def test_track_command_writes_tracked_states(tmp_path, capsys):
    rng = np.random.default_rng(8)
    states = [frame(f, [[-30.0 + 10 * f * DT, -1.75], [1.75, -20.0 + 8 * f * DT]], ["matched", "camera"], rng)
              for f in range(20)]
    src = write_states(tmp_path / "states.jsonl", states)
    out = tmp_path / "tracked.jsonl"
    assert main(["track", "--states", str(src), "--out", str(out), "--profile", "smoke"]) == 0
    assert "2 confirmed tracks" in capsys.readouterr().out
    tracked = read_states(out)
    assert len(tracked) == 20 and tracked[-1].track_status.tolist() == ["confirmed", "confirmed"]
    assert len({int(s.track_id[0]) for s in tracked}) == 1
    assert abs(tracked[-1].speed[0] - 10.0) < 1.5


def test_track_command_errors_are_one_line_and_exit_2(tmp_path, capsys):
    out = str(tmp_path / "o.jsonl")
    assert main(["track", "--states", str(tmp_path / "none.jsonl"), "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "does not exist" in err and err.count("\n") == 1
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps({"frame_id": "1", "objects": [{"id": 0}]}) + "\n")
    assert main(["track", "--states", str(bad), "--out", out]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:1" in err and err.count("\n") == 1
    assert main(["track", "--states", str(bad), "--out", out, "--data", str(tmp_path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
