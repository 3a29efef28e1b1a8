"""Step a scenario with libsumo and read its vehicles as boxes (``VehicleStates``).

libsumo runs one simulation per process: open one :class:`TrafficSimulation` at a time (the
dataset writer gives every scenario its own worker process).
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path

import numpy as np

from roadside.sim.demand import Scenario
from roadside.sim.state import VehicleStates
from roadside.sim.sumo_home import sumo_binary, sumo_home

#: Body colours of the fleet (RGB in [0, 1]): the common car colours in roughly their road shares.
PALETTE = np.array([
    [0.93, 0.93, 0.93], [0.90, 0.90, 0.92], [0.08, 0.08, 0.09], [0.12, 0.12, 0.14], [0.55, 0.56, 0.58],
    [0.70, 0.71, 0.73], [0.40, 0.41, 0.44], [0.62, 0.06, 0.06], [0.10, 0.20, 0.50], [0.18, 0.35, 0.65],
    [0.08, 0.30, 0.18], [0.55, 0.45, 0.30], [0.85, 0.55, 0.10], [0.95, 0.80, 0.15], [0.35, 0.10, 0.25],
])


def sumo_pose_to_box(front_xy: np.ndarray, angle_deg: np.ndarray, length_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """SUMO's vehicle pose to the box centre and yaw.

    SUMO reports the centre of the front bumper and a compass angle (0 = north, clockwise).

    Args:
        front_xy: ``(..., 2)`` front-bumper centre, world frame, metres.
        angle_deg: ``(...)`` compass heading in degrees.
        length_m: ``(...)`` vehicle length in metres.

    Returns:
        ``centre_xy`` ``(..., 2)`` metres and ``yaw`` ``(...)`` radians counter-clockwise from east.

    >>> c, yaw = sumo_pose_to_box(np.array([10.0, 0.0]), np.array(90.0), np.array(4.0))  # heading east
    >>> (c.round(6) + 0.0).tolist(), round(float(yaw), 6)
    ([8.0, 0.0], 0.0)
    """
    angle = np.radians(np.asarray(angle_deg, dtype=np.float64))
    heading = np.stack([np.sin(angle), np.cos(angle)], -1)
    centre = np.asarray(front_xy, dtype=np.float64) - heading * (np.asarray(length_m, dtype=np.float64)[..., None] / 2)
    yaw = (math.pi / 2 - angle + math.pi) % (2 * math.pi) - math.pi
    return centre, yaw


def sumo_output_time(time_s: float, step_length_s: float) -> float:
    """The time SUMO's own outputs (fcd, queue, E2, ...) give the state that :attr:`TrafficSimulation.time_s` reads.

    After ``n`` steps libsumo's clock reads ``n * step`` (``time_s``, what a frame's meta holds), while
    SUMO's outputs label that same state with the time at the start of the step, ``(n - 1) * step``.

    >>> sumo_output_time(40.05, 0.05)
    40.0
    """
    return round(time_s - step_length_s, 9)


def vehicle_color(track_id: str, scenario_seed: int) -> np.ndarray:
    """Deterministic body colour ``(3,)`` of a vehicle, from its id and the scenario seed."""
    return PALETTE[zlib.crc32(f"{scenario_seed}:{track_id}".encode()) % len(PALETTE)]


class TrafficSimulation:
    """A running libsumo simulation of one scenario.

    >>> # with TrafficSimulation(cfg_path, scenario, step_length_s=0.05) as sim:
    >>> #     sim.advance(20 * 60); states = sim.vehicles()
    """

    def __init__(self, sumocfg: str | Path, scenario: Scenario, step_length_s: float, options: tuple[str, ...] = ()):
        """``options``: more command-line options for SUMO (e.g. ``--output-prefix``), after the sumocfg's."""
        self.sumocfg = Path(sumocfg)
        self.options = tuple(options)
        self.scenario = scenario
        self.step_length_s = step_length_s
        self._dims = {vt.id: (vt.length_m, vt.width_m, vt.height_m) for vt in scenario.vtypes}
        self._classes = {vt.id: vt.vclass for vt in scenario.vtypes}
        self._open = False

    def __enter__(self) -> "TrafficSimulation":
        import libsumo  # deferred: libsumo holds one simulation per process: loaded when one opens

        sumo_home()
        if not self.sumocfg.is_file():
            raise FileNotFoundError(f"{self.sumocfg}: SUMO configuration does not exist")
        libsumo.start([str(sumo_binary("sumo")), "-c", str(self.sumocfg), "--step-length", str(self.step_length_s),
                       "--seed", str(self.scenario.seed), "--no-step-log", "true", "--no-warnings", "true",
                       "--duration-log.disable", "true", *self.options])
        self._sumo = libsumo
        self._open = True
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._open:
            self._sumo.close()
            self._open = False

    @property
    def time_s(self) -> float:
        """Simulated time now: ``n * step_length_s`` after ``n`` steps (what a frame's ``meta.time_s`` holds).

        SUMO's own outputs label the same state one step earlier: :func:`sumo_output_time`.
        """
        return float(self._sumo.simulation.getTime())

    def advance(self, steps: int) -> None:
        """Run ``steps`` SUMO steps of ``step_length_s`` each."""
        for _ in range(steps):
            self._sumo.simulationStep()

    def vehicles(self) -> VehicleStates:
        """The vehicles now in the network, as world-frame boxes sitting on the road."""
        v = self._sumo.vehicle
        ids = sorted(v.getIDList())
        if not ids:
            return VehicleStates.empty()
        vtypes = [v.getTypeID(i) for i in ids]
        unknown = sorted(set(vtypes) - set(self._dims))
        if unknown:
            raise KeyError(f"{self.sumocfg}: vehicles of unknown vType {unknown}")
        dims = np.array([self._dims[t] for t in vtypes])
        front = np.array([v.getPosition(i) for i in ids])
        angle = np.array([v.getAngle(i) for i in ids])
        centre, yaw = sumo_pose_to_box(front, angle, dims[:, 0])
        boxes = np.column_stack([centre, dims[:, 2] / 2, dims, yaw])
        return VehicleStates(
            track_id=np.array(ids, dtype="<U32"), vtype=np.array(vtypes, dtype="<U32"),
            vclass=np.array([self._classes[t] for t in vtypes], dtype="<U8"), boxes=boxes,
            color=np.array([vehicle_color(i, self.scenario.seed) for i in ids]),
            speed_mps=np.array([v.getSpeed(i) for i in ids]),
        )
