import matplotlib

matplotlib.use("Agg")

import pytest
from PIL import Image

from roadside.config.track import TrackConfig
from roadside.track.tracker import track_states
from roadside.twin.animate import animate_twin, longest_run, track_trails


def test_longest_run_and_animation(frames, background, tmp_path):
    _, _, truths, _, _, states = frames
    a, b = longest_run([t.scenario for t in truths], [t.time_s for t in truths])
    assert (a, b) == (0, 4)
    with pytest.raises(ValueError, match="less than 10 s"):
        animate_twin(tmp_path / "short.gif", states[a:b], background)
    path = animate_twin(tmp_path / "twin.gif", states[a:b], background, min_seconds=4.0, size_px=320)
    with Image.open(path) as im:
        assert im.n_frames == 4 and im.size == (320, 320) and im.info["duration"] == 1000


def test_tracked_states_carry_ids_and_trails(frames, background, tmp_path):
    _, _, truths, _, geoms, states = frames
    tracked = track_states(states[:4], TrackConfig(), geoms[0])  # the synthetic frames are 1 s apart
    trails = track_trails(tracked, trail_s=1.5)
    assert len(trails) == 4 and all(len(v) == 1 for v in trails[0].values())
    last = trails[-1]
    assert last and all(v.shape[1] == 2 and len(v) <= 2 for v in last.values())  # this frame and the one before
    assert set(last) <= {int(i) for i in tracked[-1].track_id}
    plain = animate_twin(tmp_path / "a.gif", states[:4], background, min_seconds=4.0, size_px=240)
    with_ids = animate_twin(tmp_path / "b.gif", tracked, background, min_seconds=4.0, size_px=240)
    assert with_ids.stat().st_size != plain.stat().st_size  # the ids and trails are drawn
