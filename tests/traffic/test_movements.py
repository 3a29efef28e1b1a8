"""Turning movements: the 12 arm pairs and the 4 U-turns, the trajectory rule, APE and flow arithmetic, empty
inputs, and the perfect tracker (SUMO's vehicles as tracks) counting exactly what SUMO counts, which is
also what each vehicle's route was."""

import numpy as np
import pytest

from roadside.detections.state import TwinState
from roadside.traffic.movements import (
    APPROACHES,
    MOVEMENTS,
    MovementCounts,
    ape,
    count_movements,
    flow_vph,
    movement,
    movements_of,
    overall_ape,
    sequence_movements,
    sumo_edges,
    trajectory_movement,
    twin_edges,
)

#: Right-hand traffic: (entry arm, exit arm) -> movement.
EXPECTED = {
    ("N", "E"): "left", ("N", "S"): "through", ("N", "W"): "right",
    ("E", "S"): "left", ("E", "W"): "through", ("E", "N"): "right",
    ("S", "W"): "left", ("S", "N"): "through", ("S", "E"): "right",
    ("W", "N"): "left", ("W", "E"): "through", ("W", "S"): "right",
    ("N", "N"): "uturn", ("E", "E"): "uturn", ("S", "S"): "uturn", ("W", "W"): "uturn",
}


def test_every_arm_pair_and_uturn():
    assert len(EXPECTED) == 16
    for (a, b), mv in EXPECTED.items():
        assert movement(a, b) == mv, (a, b)
    with pytest.raises(ValueError, match="unknown arm"):
        movement("N", "X")


def test_trajectory_rule():
    assert trajectory_movement(["", "W2C", "W2C", ":C_5", ":C_5", "C2E", "C2E"]) == ("W", "E")
    assert trajectory_movement(["W2C", "W2C", "C2E"]) is None               # one frame on the exit: too short
    assert trajectory_movement(["W2C", "W2C", "C2E"], min_frames=1) == ("W", "E")
    assert trajectory_movement(["C2E", "C2E", "W2C", "W2C"]) is None        # left before it came
    assert trajectory_movement(["W2C", "W2C", ":C_5", ":C_5"]) is None      # still in the junction
    assert trajectory_movement(["S2C", "S2C", "W2C", "W2C", "C2N", "C2N"]) == ("W", "N")  # last approach before the exit
    assert trajectory_movement([]) is None


def test_counts_land_in_their_cells():
    c = count_movements([("N", "E"), ("N", "E"), ("S", "N"), ("W", "W")])
    assert c.shape == (len(APPROACHES), len(MOVEMENTS)) and c.sum() == 4
    assert c[APPROACHES.index("N"), MOVEMENTS.index("left")] == 2
    assert c[APPROACHES.index("S"), MOVEMENTS.index("through")] == 1
    assert c[APPROACHES.index("W"), MOVEMENTS.index("uturn")] == 1
    assert count_movements([]).sum() == 0


def test_ape_and_flow_arithmetic():
    twin = np.array([[12, 0], [3, 5]])
    sumo = np.array([[10, 0], [4, 0]])
    a = ape(twin, sumo)
    assert a[0, 0] == pytest.approx(20.0) and a[1, 0] == pytest.approx(25.0)
    assert np.isnan(a[0, 1]) and np.isnan(a[1, 1])          # SUMO counted none: no percentage
    assert overall_ape(twin, sumo) == pytest.approx(100 * (2 + 1 + 5) / 14)
    assert np.isnan(overall_ape(np.zeros(2), np.zeros(2)))
    assert flow_vph(np.array([5]), 60.0).tolist() == [300.0]
    assert np.isnan(flow_vph(np.array([5]), 0.0)).all()
    m = MovementCounts(count_movements([("N", "S")]), count_movements([("N", "S"), ("N", "S")]), 30.0)
    total = m + MovementCounts.zero()
    assert total.duration_s == 30.0 and total.overall_ape == pytest.approx(50.0)
    rows = {(r["approach"], r["movement"]): r for r in total.rows()}
    assert len(rows) == 16 and rows["N", "through"]["sumo_vph"] == pytest.approx(240.0)
    assert rows["N", "through"]["ape_pct"] == pytest.approx(50.0) and np.isnan(rows["E", "left"]["ape_pct"])


def test_empty_inputs(net_file):
    from roadside.traffic.lanes import RoadMap
    road = RoadMap(net_file)
    assert twin_edges([], road) == {} and twin_edges([TwinState.empty("0", 0.1)], road) == {}
    assert movements_of({}) == {}
    assert MovementCounts.zero().rows()[0]["twin"] == 0 and np.isnan(MovementCounts.zero().overall_ape)


@pytest.mark.slow
def test_perfect_tracker_counts_what_sumo_counts(recorded):
    r = recorded
    begin, end = r.times[0] - r.step, r.times[-1] - r.step
    m = sequence_movements(r.states, r.fcd, r.road, begin, end, r.row["frames"] / r.row["rate_hz"])
    assert m.sumo.sum() >= 10, m.sumo  # a busy scenario: the comparison means something
    np.testing.assert_array_equal(m.twin, m.sumo)
    assert m.overall_ape == 0.0 and m.duration_s == pytest.approx(20.0)
    # each vehicle's movement is the one its flow was routed on (flow ids are f_<arm>_<left|straight|right>)
    sumo = movements_of(sumo_edges(r.fcd, begin, end))
    for vid, (entry, exit_) in sumo.items():
        arm, turn = vid.split(".")[0].split("_")[1:]
        assert entry == arm and movement(entry, exit_) == {"straight": "through"}.get(turn, turn), vid
    # and the twin saw the same vehicles do it (the perfect tracker's ids are the ranks of SUMO's ids)
    ids = sorted(set(r.fcd.id.tolist()))
    twin = movements_of(twin_edges(r.states, r.road))
    assert {ids[k]: v for k, v in twin.items()} == sumo
