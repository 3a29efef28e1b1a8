"""SUMO's own outputs for sequences: what write_scenario asks for, a real SUMO run writing them, the readers."""

from pathlib import Path

import numpy as np
import pytest

from roadside.config import DatasetConfig, TrafficConfig
from roadside.sim.demand import make_scenario, sumocfg_xml, write_scenario
from roadside.sim.network import ARMS, incoming_edge
from roadside.sim.outputs import (
    OUTPUT_FILES,
    PARTIAL_PREFIX,
    SumoOutputError,
    SumoOutputs,
    approach_lanes,
    e2_detectors_xml,
    finish_outputs,
    read_e2,
    read_fcd,
    read_queue,
    read_tripinfo,
)
from roadside.sim.traffic import TrafficSimulation, sumo_output_time, sumo_pose_to_box

STEP = 0.05


def test_frame_sumocfg_keeps_its_bytes():
    """Without outputs the sumocfg is what every frame dataset holds (their bytes must not change)."""
    text = sumocfg_xml(Path("a/intersection.net.xml"), Path("a/scenario_000.rou.xml"), Path("a/scenario_000.tls.xml"),
                       0.05, 123)
    assert text == (
        "<configuration>\n  <input>\n    <net-file value=\"intersection.net.xml\"/>\n"
        "    <route-files value=\"scenario_000.rou.xml\"/>\n    <additional-files value=\"scenario_000.tls.xml\"/>\n"
        "  </input>\n  <time>\n    <step-length value=\"0.05\"/>\n  </time>\n"
        "  <random_number>\n    <seed value=\"123\"/>\n  </random_number>\n"
        "  <processing>\n    <time-to-teleport value=\"-1\"/>\n  </processing>\n"
        "  <report>\n    <no-step-log value=\"true\"/>\n    <no-warnings value=\"true\"/>\n  </report>\n"
        "</configuration>\n")


def test_e2_detectors_cover_every_approach_lane_to_the_stop_line(net_file):
    lanes = approach_lanes(net_file)
    assert sorted(lanes) == sorted(ARMS)
    for arm, rows in lanes.items():
        assert [lane for lane, _ in rows] == [f"{incoming_edge(arm)}_{i}" for i in (1, 2)]  # _0 is the sidewalk
    xml = e2_detectors_xml(net_file, SumoOutputs(Path("outputs/x"), 10.0, 0.1))
    for rows in lanes.values():
        for lane, length in rows:
            assert f'lane="{lane}" pos="0.00" endPos="{length:.2f}" period="0.1" file="outputs/x/e2.xml"' in xml


def test_sumo_writes_its_outputs_and_they_are_one_step_behind_time_s(tmp_path, net_file):
    """A real SUMO run: the four outputs exist and parse, E2 sits on every approach, and the vehicles libsumo
    reports at ``time_s`` are exactly the fcd's at ``time_s - step`` (``sumo_output_time``)."""
    net = tmp_path / "intersection.net.xml"
    net.write_bytes(Path(net_file).read_bytes())
    scenario = make_scenario(DatasetConfig(), 5, 10_000)
    warmup_steps, every, frames = 601, 2, 4
    outputs = SumoOutputs(Path("outputs") / scenario.name, sumo_output_time(warmup_steps * STEP, STEP), every * STEP)
    files = write_scenario(net, scenario, TrafficConfig(), end_s=60, outputs=outputs)
    lengths = {vt.id: vt.length_m for vt in scenario.vtypes}
    seen = []
    with TrafficSimulation(files.sumocfg, scenario, STEP, ("--output-prefix", PARTIAL_PREFIX)) as sim:
        sim.advance(warmup_steps)
        for j in range(frames):
            if j:
                sim.advance(every)
            seen.append((sim.time_s, sim.vehicles()))
    folder = tmp_path / outputs.folder
    assert sorted(p.name for p in finish_outputs(folder)) == sorted(OUTPUT_FILES.values())
    assert sorted(p.name for p in folder.iterdir()) == sorted(OUTPUT_FILES.values())  # no partial files left
    assert all("generated on" not in p.read_text() for p in folder.iterdir())

    fcd = read_fcd(folder / "fcd.xml")
    np.testing.assert_allclose(fcd.times, [sumo_output_time(t, STEP) for t, _ in seen], atol=1e-9)
    assert fcd.times[0] == pytest.approx(30.0)
    for t, states in seen:
        assert len(states) > 5
        for when, expect_equal in ((sumo_output_time(t, STEP), True), (sumo_output_time(t, STEP) + every * STEP, False)):
            rows = fcd.at(when)
            if not expect_equal and not len(rows):
                continue  # the last frame has no later fcd time
            centre, _ = sumo_pose_to_box(np.column_stack([fcd.x[rows], fcd.y[rows]]), fcd.angle_deg[rows],
                                         np.array([lengths[v] for v in fcd.vtype[rows]]))
            by_id = dict(zip(fcd.id[rows], centre))
            common = [i for i, tid in enumerate(states.track_id) if tid in by_id]
            err = np.array([np.abs(by_id[states.track_id[i]] - states.boxes[i, :2]).max() for i in common])
            if expect_equal:
                assert len(common) == len(states) and err.max() < 1e-5  # fcd written with 6 decimals
            else:
                assert err.max() > 0.1  # a moving vehicle has moved by the next fcd time

    e2 = read_e2(folder / "e2.xml")
    assert set(e2.lane) == {lane for rows in approach_lanes(net).values() for lane, _ in rows}
    assert np.allclose(np.diff(np.unique(e2.begin_s)), every * STEP)
    assert e2.seen.sum() > 0
    queue = read_queue(folder / "queue.xml")
    assert np.allclose(np.diff(queue.output_times_s), every * STEP) and queue.output_times_s[0] == 0
    assert np.all(queue.length_m >= 0)
    trips = read_tripinfo(folder / "tripinfo.xml")
    assert len(trips.id) and set(trips.depart_edge) <= {incoming_edge(a) for a in ARMS}
    finished = trips.arrival_s >= 0
    assert np.all(trips.arrival_s[finished] > trips.depart_s[finished])
    assert set(trips.id[~finished]) >= set(seen[-1][1].track_id)  # still driving at the end: unfinished


def test_readers_name_the_file_for_bad_input(tmp_path):
    bad = tmp_path / "fcd.xml"
    bad.write_text('<fcd-export><timestep time="1.0"><vehicle id="a" x="1"')
    with pytest.raises(SumoOutputError, match=r"fcd\.xml: not well-formed XML") as err:
        read_fcd(bad)
    assert "\n" not in str(err.value)
    missing = tmp_path / "tripinfo.xml"
    missing.write_text('<tripinfos><tripinfo id="a" depart="1.0"/></tripinfos>')
    with pytest.raises(SumoOutputError, match=r"tripinfo\.xml: a record lacks the attribute 'vType'"):
        read_tripinfo(missing)
    with pytest.raises(SumoOutputError, match=r"nope\.xml: SUMO output does not exist"):
        read_queue(tmp_path / "nope.xml")
    e2 = tmp_path / "e2.xml"
    e2.write_text('<detector><interval begin="x" end="0.1" id="e2_N2C_1"/></detector>')
    with pytest.raises(SumoOutputError, match=r"e2\.xml: bad number in 'begin'"):
        read_e2(e2)


def test_readers_return_columns(tmp_path):
    f = tmp_path / "fcd.xml"
    f.write_text('<fcd-export><timestep time="1.00"><vehicle id="a" x="1.5" y="2" angle="90" type="car_0" '
                 'speed="3" pos="1" lane="N2C_1"/><vehicle id="b" x="4" y="5" angle="0" type="bus_1" speed="0" '
                 'pos="1" lane="E2C_2"/></timestep><timestep time="1.10"/></fcd-export>')
    fcd = read_fcd(f)
    assert fcd.id.tolist() == ["a", "b"] and fcd.x.tolist() == [1.5, 4.0] and fcd.time_s.tolist() == [1.0, 1.0]
    assert fcd.lane.tolist() == ["N2C_1", "E2C_2"] and fcd.at(1.0).tolist() == [0, 1]
    q = tmp_path / "queue.xml"
    q.write_text('<queue-export><data timestep="0.00"><lanes/></data><data timestep="0.10"><lanes>'
                 '<lane id="N2C_1" queueing_time="2.5" queueing_length="13.2" queueing_length_experimental="12.0"/>'
                 '</lanes></data></queue-export>')
    queue = read_queue(q)
    assert queue.time_s.tolist() == [0.1] and queue.length_m.tolist() == [13.2]
    assert queue.output_times_s.tolist() == [0.0, 0.1]
