"""Crossings read from the network, points on them, and SUMO's persons per crossing edge at the frames' times."""

import numpy as np
import pytest

from roadside.config import TrafficConfig
from roadside.sim.network import build_network
from roadside.sim.outputs import FcdPersons, SumoOutputError, read_fcd_persons
from roadside.traffic.crossings import read_crossings, sumo_crossing_users


@pytest.fixture(scope="module")
def crossings(tmp_path_factory):
    return read_crossings(build_network(TrafficConfig(), tmp_path_factory.mktemp("net")).net)


def test_one_crossing_per_arm_across_its_road(crossings):
    assert [c.arm for c in crossings] == ["N", "E", "S", "W"] and crossings[0].edge == ":C_c0"
    north = crossings[0]
    # the north crossing spans the north arm's road (2 x 2 lanes of 3.5 m) a few metres out of the junction
    assert north.contains(np.array([[0.0, 9.5], [6.5, 8.0], [-6.5, 11.0]])).all()
    assert not north.contains(np.array([[0.0, 0.0], [0.0, 13.0], [9.0, 9.5], [9.5, 0.0]])).any()
    assert crossings[1].contains(np.array([[9.5, 0.0]])).all()


def test_sumo_users_per_crossing_at_the_frames_times(crossings):
    persons = FcdPersons(time_s=np.array([10.0, 10.0, 10.5, 11.0, 11.0]), id=np.array(["a", "b", "a", "c", "d"]),
                         vtype=np.array(["ped_0"] * 5), x=np.zeros(5), y=np.zeros(5), angle_deg=np.zeros(5),
                         speed_mps=np.ones(5), edge=np.array([":C_c0", "N2C", ":C_c0", ":C_c2", ":C_c0"]))
    users = sumo_crossing_users(persons, np.array([10.0, 10.5]), crossings)
    assert users == {":C_c0": {"a": 10.0}, ":C_c1": {}, ":C_c2": {}, ":C_c3": {}}  # first time on it
    assert sumo_crossing_users(persons, np.array([11.0]), crossings)[":C_c2"] == {"c": 11.0}


def test_signal_cycle_of_a_scenario(tmp_path):
    from roadside.config import DatasetConfig
    from roadside.sim.demand import make_scenario, write_scenario
    from roadside.traffic.crossings import signal_cycle_s

    net = build_network(TrafficConfig(), tmp_path).net
    s = make_scenario(DatasetConfig(), 0, 0)
    cycle = signal_cycle_s(write_scenario(net, s, TrafficConfig(), end_s=10).tls)
    assert np.isclose(cycle, sum(s.green_s) + 2 * (5 + 3))  # two greens, two left-turn and two yellow phases


def test_fcd_persons_reader(tmp_path):
    f = tmp_path / "fcd.xml"
    f.write_text('<fcd-export>\n<timestep time="60.00">\n'
                 '<vehicle id="v" x="1" y="2" angle="0" type="car_0" speed="3" pos="1" lane="N2C_1" slope="0"/>\n'
                 '<person id="ped_N2C_C2S.0" x="-9.2" y="20.5" angle="180" type="ped_4" speed="1.2" pos="3" '
                 'edge=":C_c3" slope="0"/>\n</timestep>\n</fcd-export>\n')
    p = read_fcd_persons(f)
    assert p.id.tolist() == ["ped_N2C_C2S.0"] and p.edge.tolist() == [":C_c3"] and p.time_s.tolist() == [60.0]
    with pytest.raises(SumoOutputError, match="does not exist"):
        read_fcd_persons(tmp_path / "missing.xml")


def _state(time_s, xy, types, track_id, status):
    from roadside.detections.state import TwinState

    n = len(xy)
    boxes = np.column_stack([np.asarray(xy, float), np.full(n, 0.9), np.tile([0.8, 0.6, 1.73], (n, 1)), np.zeros(n)])
    return TwinState(f"{int(time_s * 10):06d}", time_s, np.arange(n), np.array(types, "<U16"), np.full(n, "lidar"), boxes,
                     np.full(n, 0.8), np.full(n, 0.8), np.full(n, np.nan), np.full(n, -1), np.full((n, 4), np.nan),
                     np.arange(n), np.full(n, -1), track_id=np.array(track_id), track_status=np.array(status))


def test_the_twin_counts_each_pedestrian_track_once_per_crossing_against_sumo(crossings):
    from roadside.traffic.crossings import twin_crossing_table, twin_crossing_users

    # track 7 walks over the north crossing (coasting for one frame), track 8 is a car on it, track 9 stays tentative
    states = [_state(10.0, [[-3.0, 9.5], [0.0, 9.5], [4.0, 9.4]], ["Pedestrian", "Car", "Pedestrian"], [7, 8, 9],
                     ["confirmed", "confirmed", "tentative"]),
              _state(10.5, [[-2.3, 9.5], [0.0, 9.0]], ["Pedestrian", "Car"], [7, 8], ["coasting", "confirmed"]),
              _state(11.0, [[9.5, 0.5]], ["Pedestrian"], [12], ["confirmed"])]
    users = twin_crossing_users(states, crossings, 0.05)
    # times as SUMO's outputs label a frame's state (one step before the frame's time)
    assert users[":C_c0"] == {7: 9.95} and users[":C_c1"] == {12: 10.95} and users[":C_c2"] == {}
    persons = FcdPersons(time_s=np.array([9.95, 10.45, 10.95, 10.95]), id=np.array(["a", "a", "b", "c"]),
                         vtype=np.array(["ped_0"] * 4), x=np.zeros(4), y=np.zeros(4), angle_deg=np.zeros(4),
                         speed_mps=np.ones(4), edge=np.array([":C_c0", ":C_c0", ":C_c0", ":C_c1"]))
    rows = twin_crossing_table(states, persons, crossings, 0.05)
    north, east = rows[0], rows[1]
    assert (north["twin"], north["sumo"], north["difference"]) == (1, 2, -1)
    assert (east["twin"], east["sumo"], east["difference"]) == (1, 1, 0)
    cycles = twin_crossing_table(states, persons, crossings, 0.05, cycle_s=10.75)
    assert [(r["cycle"], r["twin"], r["sumo"]) for r in cycles if r["arm"] == "N"] == [(0, 1, 1), (1, 0, 1)]
    with pytest.raises(ValueError, match="no twin states"):
        twin_crossing_table([], persons, crossings, 0.05)
