import numpy as np

from roadside.geometry import box_corners
from roadside.scene.preview import queued_traffic
from roadside.scene.roads import lane_polygon


def test_queued_traffic_stands_in_lanes_without_overlaps(world):
    states = queued_traffic(world.layout, 40, np.random.default_rng(0))
    assert 20 <= len(states) <= 40 and set(states.vclass) <= {"car", "van", "truck", "bus"}
    lanes = [lane_polygon(ln.shape, ln.width) for ln in world.layout.vehicle_lanes]
    centres = states.boxes[:, :2]
    for c, box in zip(centres, states.boxes):
        inside = [np.all(c >= p.min(0) - 1e-6) and np.all(c <= p.max(0) + 1e-6) for p in lanes]
        assert any(inside)
        assert box[2] == box[5] / 2  # standing on the road
    # footprints of vehicles sharing a lane do not overlap (axis-aligned arms: compare intervals)
    corners = box_corners(states.boxes)[:, :4, :2]
    lo, hi = corners.min(1), corners.max(1)
    for i in range(len(states)):
        for j in range(i + 1, len(states)):
            assert np.any(hi[i] <= lo[j] + 1e-6) or np.any(hi[j] <= lo[i] + 1e-6), (i, j)
    # one size per vType, as in SUMO
    for vt in set(states.vtype):
        dims = states.boxes[states.vtype == vt, 3:6]
        assert np.allclose(dims, dims[0])
    again = queued_traffic(world.layout, 40, np.random.default_rng(0))
    np.testing.assert_array_equal(again.boxes, states.boxes)
