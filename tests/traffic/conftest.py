"""A real sequence for the traffic measures: one 20 s test sequence of a busy scenario (SUMO's own fcd and E2
outputs, recorded once per session, about 30 s), and SUMO's vehicles as a perfect tracker's states on it."""

import json
from dataclasses import dataclass, replace

import pytest

from roadside.config import load_profile
from roadside.dataset.sequences import simulate_sequences
from roadside.sim.outputs import read_e2, read_fcd
from roadside.traffic.lanes import RoadMap
from roadside.traffic.vehicles import perfect_states, vtype_sizes


@dataclass(frozen=True)
class Recorded:
    root: object
    scenario: int
    row: dict
    step: float
    fcd: object
    e2: object
    sizes: dict
    road: RoadMap
    states: list  # SUMO's vehicles as a perfect tracker's states, one per frame
    times: list   # the frames' meta.time_s


@pytest.fixture(scope="session")
def recorded(tmp_path_factory):
    p = load_profile("smoke")
    p = replace(p, dataset=replace(p.dataset, demand_veh_h_range=(1500.0, 2500.0)),
                sequences=replace(p.sequences, val_sequences=0, test_sequences=1, duration_s=20.0, warmup_s=40.0))
    root = tmp_path_factory.mktemp("traffic") / "seq"
    simulate_sequences(p, root, workers=1, progress=False)
    index = json.loads((root / "sequences.json").read_text())
    step, (row,) = index["step_length_s"], index["sequences"]
    scenario = row["scenario"]
    fcd = read_fcd(root / row["sumo_outputs"]["fcd"])
    sizes = vtype_sizes(root / "sumo" / f"{row['name']}.rou.xml")
    times = [round(row["first_time_s"] + j / row["rate_hz"], 6) for j in range(row["frames"])]
    return Recorded(root, scenario, row, step, fcd, read_e2(root / row["sumo_outputs"]["e2"]), sizes,
                    RoadMap(root / "sumo" / "intersection.net.xml"), perfect_states(fcd, sizes, times, step), times)
