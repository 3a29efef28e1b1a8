"""Speeds: the gated optimal matching, RMSE and stop counting by hand, empty inputs, and the perfect tracker
(SUMO's vehicles as tracks, boxes from the front bumper) matching every SUMO vehicle with zero speed error."""

import numpy as np
import pytest

from roadside.detections.state import TwinState
from roadside.traffic.movements import APPROACHES
from roadside.traffic.speeds import SpeedSample, count_stops, match_centres, rmse, sequence_speeds


def test_matching_is_optimal_and_gated():
    # greedy would give b0 to a0 (0.9 m) and leave a1 unmatched; the optimum matches both
    a = np.array([[0.0, 0.0], [1.8, 0.0]])
    b = np.array([[0.9, 0.0], [-1.0, 0.0]])
    i, j = match_centres(a, b)
    assert sorted(zip(i.tolist(), j.tolist())) == [(0, 1), (1, 0)]
    i, j = match_centres(np.array([[0.0, 0.0]]), np.array([[2.5, 0.0]]))  # beyond 2 m
    assert len(i) == 0 and len(j) == 0
    assert [len(x) for x in match_centres(np.zeros((0, 2)), b)] == [0, 0]
    assert [len(x) for x in match_centres(a, np.zeros((0, 2)))] == [0, 0]


def test_rmse_and_stops():
    assert rmse(np.array([1.0, -1.0, 1.0, -1.0])) == 1.0 and np.isnan(rmse(np.zeros(0)))
    assert count_stops(np.array([0.0, 0.0, 0.5])) == 0           # never above: not a stop
    assert count_stops(np.array([8.0, 6.0, 1.0, 0.0, 0.0])) == 1
    assert count_stops(np.array([8.0, 1.0, 2.0, 1.0, 2.0])) == 2  # each fall below the threshold
    assert count_stops(np.array([8.0, np.nan, 1.0])) == 1         # NaN (no velocity) skipped
    assert count_stops(np.zeros(0)) == 0


def test_empty_inputs(recorded):
    s = sequence_speeds([], recorded.fcd, recorded.sizes, recorded.road, recorded.step)
    assert s.twin_mps.size == 0 and np.isnan(s.rmse_mps) and np.isnan(s.twin_stops_per_vehicle)
    s = sequence_speeds([TwinState.empty("0", recorded.times[0])], recorded.fcd, recorded.sizes, recorded.road,
                        recorded.step)
    assert s.twin_mps.size == 0 and s.sumo_vehicles > 0 and s.twin_vehicles == 0
    e = SpeedSample.empty() + SpeedSample.empty()
    assert [r["twin_samples"] for r in e.approach_rows()] == [0] * 4 and np.isnan(e.approach_rows()[0]["twin_p50_mps"])


@pytest.mark.slow
def test_perfect_tracker_has_no_speed_error(recorded):
    r = recorded
    s = sequence_speeds(r.states, r.fcd, r.sizes, r.road, r.step)
    rows = sum(len(r.fcd.at(t - r.step)) for t in r.times)
    assert s.twin_mps.size == rows  # every vehicle matched to itself
    assert s.rmse_mps < 1e-9 and s.sumo_mps.max() > 5
    assert s.twin_stops == s.sumo_stops > 0 and s.twin_vehicles == s.sumo_vehicles
    for a in APPROACHES:
        np.testing.assert_allclose(np.sort(s.twin_by_approach[a]), np.sort(s.sumo_by_approach[a]), atol=1e-9)
    # a twin that reads 10 % fast: the RMSE is 10 % of SUMO's speeds' RMS
    fast = [TwinState(**{**st.__dict__, "velocity": st.velocity * 1.1}) for st in r.states]
    f = sequence_speeds(fast, r.fcd, r.sizes, r.road, r.step)
    assert f.rmse_mps == pytest.approx(0.1 * np.sqrt(np.mean(f.sumo_mps ** 2)), rel=1e-6)
