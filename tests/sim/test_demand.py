import xml.etree.ElementTree as ET

import numpy as np

from roadside.config import DatasetConfig, TrafficConfig
from roadside.sim.demand import DIMENSIONS_M, _exits, make_scenario, make_scenarios, write_scenario
from roadside.sim.network import build_network


def test_scenarios_are_seeded_and_distinct():
    ds = DatasetConfig()
    assert make_scenario(ds, 5, 3) == make_scenario(ds, 5, 3)
    assert make_scenario(ds, 5, 3) != make_scenario(ds, 6, 3)
    scenarios = make_scenarios(ds, 5)
    assert len({s.demand_veh_h for s in scenarios}) == ds.num_scenarios
    assert [s.split for s in scenarios].count("test") == ds.test_scenarios


def test_demand_within_configured_range_and_mix_normalised():
    ds = DatasetConfig(demand_veh_h_range=(400.0, 600.0))
    for s in make_scenarios(ds, 1):
        assert max(s.demand_veh_h) <= 600 * 1.15 + 1e-6
        assert min(s.demand_veh_h) >= 400 * 0.45 * 0.85 - 1e-6
        assert abs(sum(s.mix) - 1) < 1e-3 and abs(sum(s.turn_right_straight_left) - 1) < 1e-3
        lo, hi = ds.green_s_range
        assert all(lo <= g <= hi for g in s.green_s)


def test_vtype_dimensions_vary_realistically():
    s = make_scenario(DatasetConfig(), 2, 0)
    for vclass, ((l0, l1), (w0, w1), (h0, h1)) in DIMENSIONS_M.items():
        dims = np.array([(v.length_m, v.width_m, v.height_m) for v in s.vtypes if v.vclass == vclass])
        assert len(dims) >= 2
        assert np.all((dims[:, 0] >= l0 - 0.01) & (dims[:, 0] <= l1 + 0.01))
        assert np.all((dims[:, 1] >= w0 - 0.01) & (dims[:, 1] <= w1 + 0.01))
        assert np.all((dims[:, 2] >= h0 - 0.01) & (dims[:, 2] <= h1 + 0.01))
        assert np.ptp(dims[:, 0]) > 0  # not all the same vehicle


def test_turns_drive_on_the_right():
    # from the north heading south: right = west, straight = south, left = east
    assert _exits("N") == ("W", "S", "E")
    assert _exits("E") == ("N", "W", "S")


def test_scenario_files(tmp_path):
    net = build_network(TrafficConfig(), tmp_path).net
    s = make_scenario(DatasetConfig(), 0, 1)
    files = write_scenario(net, s, TrafficConfig(), end_s=300)
    routes = ET.parse(files.routes).getroot()
    assert len(routes.findall("vType")) == len(s.vtypes)
    assert len(routes.findall("flow")) == 12  # 4 arms x 3 movements
    tls = ET.parse(files.tls).getroot().find("tlLogic")
    durations = sorted(float(p.get("duration")) for p in tls.findall("phase"))
    assert sorted(s.green_s) == durations[-2:]
    cfg = ET.parse(files.sumocfg).getroot()
    assert cfg.find("input/net-file").get("value") == net.name
    assert cfg.find("random_number/seed").get("value") == str(s.seed)
