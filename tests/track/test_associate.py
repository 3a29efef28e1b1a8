import numpy as np

from roadside.track.associate import gated_assignment
from roadside.track.tracker import Tracker
from tests.track.helpers import CONFIG, GEOM, frame


def test_assignment_is_optimal_not_greedy_and_never_leaves_the_gate():
    cost = np.array([[1.0, 2.0], [1.5, 10.0]])  # greedy takes (0, 0) and pays 11; optimal pays 3.5
    rows, cols = gated_assignment(cost, np.ones_like(cost, dtype=bool))
    assert list(zip(rows, cols)) == [(0, 1), (1, 0)]
    rows, cols = gated_assignment(cost, np.array([[True, False], [False, False]]))
    assert list(zip(rows, cols)) == [(0, 0)]
    rows, cols = gated_assignment(np.zeros((0, 3)), np.zeros((0, 3), dtype=bool))
    assert len(rows) == len(cols) == 0


def test_gating_rejects_a_far_detection():
    tracker = Tracker(CONFIG, GEOM)
    outs = [tracker.update(frame(f, [[-30.0 + f, -1.75]], ["lidar"])) for f in range(5)]
    tid = outs[-1].track_id[0]
    # the car's next detection 6 m off its prediction (LiDAR: 0.3 m): not the same car
    jumped = tracker.update(frame(5, [[-25.0 + 6.0, -1.75]], ["lidar"]))
    assert jumped.track_status[0] == "tentative" and jumped.track_id[0] != tid
    assert "coasting" in jumped.track_status and jumped.track_id[jumped.track_status == "coasting"][0] == tid
