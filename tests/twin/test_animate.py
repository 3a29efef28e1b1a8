import matplotlib

matplotlib.use("Agg")

import pytest
from PIL import Image

from roadside.twin.animate import animate_twin, longest_run


def test_longest_run_and_animation(frames, background, tmp_path):
    _, _, truths, _, _, states = frames
    a, b = longest_run([t.scenario for t in truths], [t.time_s for t in truths])
    assert (a, b) == (0, 4)
    with pytest.raises(ValueError, match="less than 10 s"):
        animate_twin(tmp_path / "short.gif", states[a:b], background)
    path = animate_twin(tmp_path / "twin.gif", states[a:b], background, min_seconds=4.0, size_px=320)
    with Image.open(path) as im:
        assert im.n_frames == 4 and im.size == (320, 320) and im.info["duration"] == 1000
