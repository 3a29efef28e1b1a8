"""Seeded traffic demand: scenarios, SUMO vTypes with realistic dimension spread, flows, signal timing.

A dataset is a set of scenarios; scenario ``i`` of a dataset with seed ``s`` draws everything
from ``np.random.default_rng([s, i])``: the demand of each arm, the vehicle mix, the turning
ratios, the green time of each signal phase and the vehicle types. The scenario becomes three
files a user can open in sumo-gui: ``scenario_III.rou.xml`` (vTypes, routes, flows),
``scenario_III.tls.xml`` (the signal program) and ``scenario_III.sumocfg``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from roadside.atomic import write_text_atomic
from roadside.config import DatasetConfig, TrafficConfig
from roadside.sim.network import JUNCTION_ID, incoming_edge, outgoing_edge
from roadside.sim.outputs import SumoOutputs, e2_detectors_xml, output_options
from roadside.sim.state import VEHICLE_CLASSES

#: Dimension ranges (metres, uniform) per vehicle class: (length, width, height).
#: Cars from city cars to estates, vans from small vans to high-roof panel vans, rigid trucks,
#: and 12 m city buses; close to the spread of European registrations.
DIMENSIONS_M = {
    "car": ((3.7, 5.0), (1.65, 1.95), (1.40, 1.70)),
    "van": ((4.8, 6.2), (1.90, 2.10), (1.90, 2.70)),
    "truck": ((6.5, 10.0), (2.35, 2.55), (3.00, 3.80)),
    "bus": ((10.5, 12.5), (2.50, 2.55), (3.00, 3.30)),
}
#: SUMO vehicle class and driving parameters per class.
SUMO_CLASS = {
    "car": {"vClass": "passenger", "accel": "2.6", "decel": "4.5", "maxSpeed": "16.7", "minGap": "2.0"},
    "van": {"vClass": "delivery", "accel": "2.0", "decel": "4.0", "maxSpeed": "15.3", "minGap": "2.5"},
    "truck": {"vClass": "truck", "accel": "1.3", "decel": "4.0", "maxSpeed": "13.9", "minGap": "2.5"},
    "bus": {"vClass": "bus", "accel": "1.2", "decel": "4.0", "maxSpeed": "13.9", "minGap": "3.0"},
}
#: vType variants per class in one scenario (each its own dimensions and mesh).
VARIANTS = {"car": 8, "van": 4, "truck": 3, "bus": 2}
#: Order of arms for turning: right, straight, left of an approach from ``arm``.
_CLOCKWISE = ("N", "E", "S", "W")


@dataclass(frozen=True)
class VehicleType:
    """One SUMO vType: a vehicle class with fixed dimensions (metres)."""

    id: str
    vclass: str
    length_m: float
    width_m: float
    height_m: float


@dataclass(frozen=True)
class Scenario:
    """One seeded traffic scenario: a SUMO run recorded into consecutive frames of one split.

    Attributes:
        index: scenario number within the dataset.
        seed: SUMO's random seed (and the root of everything drawn for the scenario).
        split: ``train``, ``val`` or ``test``.
        demand_veh_h: vehicles per hour entering from each arm (``N E S W``).
        mix: fraction of each class in :data:`VEHICLE_CLASSES` order.
        turn_right_straight_left: fractions of an approach turning right, going straight, turning left.
        green_s: green time of the north-south and the east-west phase, seconds.
        vtypes: the vTypes vehicles are drawn from.
    """

    index: int
    seed: int
    split: str
    demand_veh_h: tuple[float, float, float, float]
    mix: tuple[float, float, float, float]
    turn_right_straight_left: tuple[float, float, float]
    green_s: tuple[float, float]
    vtypes: tuple[VehicleType, ...]

    @property
    def name(self) -> str:
        return f"scenario_{self.index:03d}"


def make_scenario(dataset: DatasetConfig, seed: int, index: int) -> Scenario:
    """Draw scenario ``index`` of a dataset with seed ``seed`` (deterministic)."""
    rng = np.random.default_rng([seed, index])
    lo, hi = dataset.demand_veh_h_range
    base = rng.uniform(lo, hi)
    main_axis_ns = rng.random() < 0.5  # which road is the main road
    side_factor = rng.uniform(0.45, 0.9)
    factors = np.array([1.0, side_factor, 1.0, side_factor]) if main_axis_ns else np.array([side_factor, 1.0, side_factor, 1.0])
    demand = base * factors * rng.uniform(0.85, 1.15, size=4)

    nominal = np.array(list(dataset.mix.normalised().values()))
    jitter = np.exp(rng.uniform(-dataset.mix_jitter, dataset.mix_jitter, size=4))
    mix = nominal * jitter
    mix /= mix.sum()

    turns = rng.dirichlet([4.0, 12.0, 4.0])
    g_lo, g_hi = dataset.green_s_range
    green = rng.uniform(g_lo, g_hi, size=2)

    vtypes = []
    for vclass in VEHICLE_CLASSES:
        (l_lo, l_hi), (w_lo, w_hi), (h_lo, h_hi) = DIMENSIONS_M[vclass]
        for v in range(VARIANTS[vclass]):
            vtypes.append(VehicleType(id=f"{vclass}_{v}", vclass=vclass,
                                      length_m=round(float(rng.uniform(l_lo, l_hi)), 2),
                                      width_m=round(float(rng.uniform(w_lo, w_hi)), 2),
                                      height_m=round(float(rng.uniform(h_lo, h_hi)), 2)))
    sumo_seed = int(rng.integers(1, 2**31 - 1))
    return Scenario(index=index, seed=sumo_seed, split=dataset.split_of(index),
                    demand_veh_h=tuple(round(float(d), 1) for d in demand),
                    mix=tuple(round(float(m), 4) for m in mix),
                    turn_right_straight_left=tuple(round(float(t), 4) for t in turns),
                    green_s=(round(float(green[0]), 1), round(float(green[1]), 1)), vtypes=tuple(vtypes))


def make_scenarios(dataset: DatasetConfig, seed: int) -> list[Scenario]:
    """All ``dataset.num_scenarios`` scenarios of a dataset seed."""
    return [make_scenario(dataset, seed, i) for i in range(dataset.num_scenarios)]


def _exits(arm: str) -> tuple[str, str, str]:
    """Exit arms (right, straight, left) for traffic approaching from ``arm`` (driving on the right)."""
    i = _CLOCKWISE.index(arm)
    # Coming from the north and heading south, right is west, left is east.
    return _CLOCKWISE[(i - 1) % 4], _CLOCKWISE[(i + 2) % 4], _CLOCKWISE[(i + 1) % 4]


def routes_xml(scenario: Scenario, end_s: float) -> str:
    """The ``.rou.xml``: vTypes, one vTypeDistribution per class mix, routes and Poisson flows."""
    root = ET.Element("routes")
    mix = dict(zip(VEHICLE_CLASSES, scenario.mix))
    for vt in scenario.vtypes:
        attrs = {"id": vt.id, "length": f"{vt.length_m:.2f}", "width": f"{vt.width_m:.2f}",
                 "height": f"{vt.height_m:.2f}", "sigma": "0.5", "guiShape": {"car": "passenger", "van": "delivery",
                                                                              "truck": "truck", "bus": "bus"}[vt.vclass]}
        attrs.update(SUMO_CLASS[vt.vclass])
        ET.SubElement(root, "vType", attrs)
    dist = ET.SubElement(root, "vTypeDistribution", {"id": "mix"})
    dist.set("vTypes", " ".join(vt.id for vt in scenario.vtypes))
    dist.set("probabilities", " ".join(f"{mix[vt.vclass] / VARIANTS[vt.vclass]:.6f}" for vt in scenario.vtypes))
    for arm, demand in zip(_CLOCKWISE, scenario.demand_veh_h):
        for exit_arm, share, move in zip(_exits(arm), scenario.turn_right_straight_left, ("right", "straight", "left")):
            route_id = f"{arm}_{move}"
            ET.SubElement(root, "route", {"id": route_id, "edges": f"{incoming_edge(arm)} {outgoing_edge(exit_arm)}"})
            rate = demand * share / 3600.0
            if rate <= 0:
                continue
            ET.SubElement(root, "flow", {"id": f"f_{route_id}", "type": "mix", "route": route_id, "begin": "0",
                                         "end": f"{end_s:.1f}", "period": f"exp({rate:.6f})", "departLane": "best",
                                         "departSpeed": "max", "departPos": "base"})
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def tls_xml(net_file: Path, scenario: Scenario) -> str:
    """The scenario's signal program: netconvert's phases with this scenario's green times.

    The two long green phases of the default program (north-south, east-west) take the
    scenario's ``green_s``; the short left-turn, yellow and all-red phases keep their durations.
    """
    tree = ET.parse(net_file)
    logic = tree.getroot().find(f"tlLogic[@id='{JUNCTION_ID}']")
    if logic is None:
        raise ValueError(f"{net_file}: no traffic light program for junction {JUNCTION_ID}")
    root = ET.Element("additional")
    out = ET.SubElement(root, "tlLogic", {"id": JUNCTION_ID, "type": "static", "programID": scenario.name,
                                          "offset": "0"})
    long_phases = [p for p in logic.findall("phase") if float(p.get("duration")) >= 10]
    for phase in logic.findall("phase"):
        duration = float(phase.get("duration"))
        if phase in long_phases:
            duration = scenario.green_s[long_phases.index(phase) % 2]
        ET.SubElement(out, "phase", {"duration": f"{duration:.1f}", "state": phase.get("state")})
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def sumocfg_xml(net: Path, routes: Path, tls: Path, step_length_s: float, seed: int,
                outputs: SumoOutputs | None = None, e2: Path | None = None) -> str:
    """A ``.sumocfg`` that opens the network, routes and signal program in sumo or sumo-gui.

    With ``outputs`` (sequences only) it also makes SUMO write its measurements (:mod:`roadside.sim.outputs`)
    and loads the E2 detectors ``e2``; without, the text is what frame datasets always had.
    """
    additional = tls.name if e2 is None else f"{tls.name},{e2.name}"
    output = ""
    if outputs is not None:
        output = "  <output>\n" + "".join(f"    <{k} value={quoteattr(v)}/>\n" for k, v in output_options(outputs)) + \
            "  </output>\n"
    return (
        "<configuration>\n"
        f"  <input>\n    <net-file value={quoteattr(net.name)}/>\n    <route-files value={quoteattr(routes.name)}/>\n"
        f"    <additional-files value={quoteattr(additional)}/>\n  </input>\n"
        f"{output}"
        f'  <time>\n    <step-length value="{step_length_s}"/>\n  </time>\n'
        f'  <random_number>\n    <seed value="{seed}"/>\n  </random_number>\n'
        '  <processing>\n    <time-to-teleport value="-1"/>\n  </processing>\n'
        "  <report>\n    <no-step-log value=\"true\"/>\n    <no-warnings value=\"true\"/>\n  </report>\n"
        "</configuration>\n"
    )


@dataclass(frozen=True)
class ScenarioFiles:
    routes: Path
    tls: Path
    sumocfg: Path


def write_scenario(net_file: Path, scenario: Scenario, traffic: TrafficConfig, end_s: float,
                   outputs: SumoOutputs | None = None) -> ScenarioFiles:
    """Write the scenario's routes, signal program and sumocfg next to the network.

    ``outputs`` (sequences only): SUMO also writes its own measurements there (fcd, queues, trip infos
    and E2 detectors on every approach, ``scenario_III.e2.xml``); see :mod:`roadside.sim.outputs`.
    """
    folder = net_file.parent
    files = ScenarioFiles(folder / f"{scenario.name}.rou.xml", folder / f"{scenario.name}.tls.xml",
                          folder / f"{scenario.name}.sumocfg")
    write_text_atomic(files.routes, routes_xml(scenario, end_s))
    write_text_atomic(files.tls, tls_xml(net_file, scenario))
    e2 = None
    if outputs is not None:
        e2 = folder / f"{scenario.name}.e2.xml"
        write_text_atomic(e2, e2_detectors_xml(net_file, outputs))
        (folder / outputs.folder).mkdir(parents=True, exist_ok=True)
    write_text_atomic(files.sumocfg, sumocfg_xml(net_file, files.routes, files.tls, traffic.step_length_s,
                                                 scenario.seed, outputs, e2))
    return files
