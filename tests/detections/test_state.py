import json

import numpy as np
import pytest

from roadside.detections.state import TwinState, TwinStateError, format_state, parse_state, read_states, write_states
from roadside.fusion.fuse import fuse_frame
from tests.fusion.helpers import GEOM, box_on_arm, camera, image_boxes, lidar, no_camera


def sample_state(frame_id="000001", time_s=12.5) -> TwinState:
    a, b, c = box_on_arm(2, 20.0, -1.75), box_on_arm(0, 30.0, 1.75), box_on_arm(3, 15.0, 1.75)
    ba, _ = image_boxes(a[None], 2)
    bc, _ = image_boxes(c[None], 3)
    cams = [no_camera(), no_camera(), camera(ba, [0.9]), camera(bc, [0.7], ["Car"])]
    return fuse_frame(lidar(np.stack([a, b]), [0.8, 0.6]), cams, GEOM, frame_id=frame_id, time_s=time_s)


def test_round_trip_keeps_every_field(tmp_path):
    states = [sample_state("000001", 1.0), sample_state("000002", 2.0), TwinState.empty("000003", 3.0)]
    assert states[0].counts() == {"matched": 1, "camera": 1, "lidar": 1}
    path = write_states(tmp_path / "twin" / "states.jsonl", states)
    back = read_states(path)
    assert [s.frame_id for s in back] == ["000001", "000002", "000003"] and len(back[2]) == 0
    for a, b in zip(states, back):
        assert a.time_s == b.time_s
        np.testing.assert_array_equal(a.ids, b.ids)
        np.testing.assert_array_equal(a.sources, b.sources)
        np.testing.assert_array_equal(a.types, b.types)
        np.testing.assert_allclose(a.boxes, b.boxes, atol=1e-3)
        np.testing.assert_allclose(a.scores, b.scores, atol=1e-4)
        np.testing.assert_allclose(a.lidar_scores, b.lidar_scores, atol=1e-4)  # NaN == NaN here
        np.testing.assert_allclose(a.bbox, b.bbox, atol=1e-2)
        np.testing.assert_array_equal(a.cameras, b.cameras)
        np.testing.assert_array_equal(a.lidar_index, b.lidar_index)
    line = json.loads(path.read_text().splitlines()[0])
    assert line["frame"] == "world" and line["objects"][2]["lidar_score"] is None  # camera-only: null
    assert not list(tmp_path.glob("twin/.*tmp*"))  # atomic write leaves no temporary file


@pytest.mark.parametrize("line, message", [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "expected a JSON object"),
    ('{"frame_id": 7, "objects": []}', "'frame_id' must be a string"),
    ('{"frame_id": "1", "objects": {}}', "'objects' must be a list"),
    ('{"frame_id": "1", "objects": [{"id": 0, "class": "Car", "source": "radar"}]}', "'source' must be one of"),
    ('{"frame_id": "1", "objects": [{"id": 0, "class": "Car", "source": "lidar", "position": [1, 2], '
     '"size": [4, 2, 1.5], "yaw": 0, "score": 0.5}]}', "'position' must be a list of 3"),
    ('{"frame_id": "1", "objects": [{"id": 0, "class": "Car", "source": "lidar", "position": [1, 2, 0], '
     '"size": [4, 2, 1.5], "yaw": 0}]}', "missing 'score'"),
])
def test_malformed_lines_name_file_line_and_problem(tmp_path, line, message):
    good = format_state(sample_state())
    path = tmp_path / "bad.jsonl"
    path.write_text(good + "\n\n" + line + "\n")
    with pytest.raises(TwinStateError, match=message) as err:
        read_states(path)
    assert f"{path}:3" in str(err.value)


def test_duplicate_ids_and_missing_file_are_errors(tmp_path):
    d = json.loads(format_state(sample_state()))
    d["objects"][1]["id"] = d["objects"][0]["id"]
    with pytest.raises(TwinStateError, match="unique"):
        parse_state(json.dumps(d))
    with pytest.raises(TwinStateError, match="does not exist"):
        read_states(tmp_path / "none.jsonl")


def test_state_checks_its_columns():
    s = sample_state()
    with pytest.raises(ValueError, match="boxes"):
        TwinState(**{**s.__dict__, "boxes": s.boxes[:, :6]})
    with pytest.raises(ValueError, match="unknown source"):
        TwinState(**{**s.__dict__, "sources": np.array(["matched", "radar", "lidar"])})


def tracked_state() -> TwinState:
    s = sample_state()
    return TwinState(**{**s.__dict__, "track_id": np.array([4, 7, -1]), "velocity": np.array([[3.0, -1.5], [0.0, 0.0],
                                                                                              [np.nan, np.nan]]),
                        "age": np.array([1.2, 0.0, np.nan]), "track_status": np.array(["confirmed", "tentative", ""])})


def test_track_columns_default_to_untracked_and_give_speed_and_heading():
    s = sample_state()
    assert s.track_id.tolist() == [-1] * 3 and s.track_status.tolist() == [""] * 3 and not s.tracked
    assert np.isnan(s.velocity).all() and np.isnan(s.age).all() and np.isnan(s.speed).all()
    t = tracked_state()
    assert t.tracked and t.select(np.array([True, False, True])).track_id.tolist() == [4, -1]
    np.testing.assert_allclose(t.speed[:2], [np.hypot(3.0, 1.5), 0.0])
    np.testing.assert_allclose(t.heading[0], np.arctan2(-1.5, 3.0))
    with pytest.raises(ValueError, match="unknown status"):
        TwinState(**{**t.__dict__, "track_status": np.array(["confirmed", "lost", ""])})
    with pytest.raises(ValueError, match="velocity"):
        TwinState(**{**t.__dict__, "velocity": np.zeros((3, 3))})


def test_track_columns_round_trip_and_old_lines_read_as_untracked(tmp_path):
    t = tracked_state()
    back = read_states(write_states(tmp_path / "tracked.jsonl", [t]))[0]
    np.testing.assert_array_equal(back.track_id, t.track_id)
    np.testing.assert_allclose(back.velocity, t.velocity)  # NaN == NaN here
    np.testing.assert_allclose(back.age, t.age)
    np.testing.assert_array_equal(back.track_status, t.track_status)
    objects = json.loads(format_state(t))["objects"]
    assert objects[0]["track_id"] == 4 and objects[0]["velocity"] == [3.0, -1.5] and objects[0]["age"] == 1.2
    assert "track_id" not in objects[2]  # untracked objects write as before the tracker
    old = json.loads(format_state(sample_state()))
    assert all("track_status" not in o for o in old["objects"])
    untracked = parse_state(json.dumps(old))
    assert untracked.track_id.tolist() == [-1] * 3 and untracked.track_status.tolist() == [""] * 3
    objects[1]["track_status"] = "lost"
    with pytest.raises(TwinStateError, match="'track_status' must be one of"):
        parse_state(json.dumps({"frame_id": "1", "objects": objects}))
