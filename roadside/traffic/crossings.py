"""Pedestrians per crossing: counted from the ground truth of a recording, against SUMO's own floating-car data.

A crossing is SUMO's crossing lane at the junction (``:C_cK_0``: a straight centre line and a width, read from
the network), named by the arm whose road it crosses. A pedestrian *uses* a crossing in a recording when it is
on it in at least one frame:

* **ground truth**: the ``Pedestrian`` rows of ``label_velo`` with their SUMO ids (``meta.track_id``), their box
  centres taken to the world frame and tested against the crossing's rectangle;
* **SUMO**: the ``<person>`` rows of ``fcd.xml`` at the same output times (one per frame), on the crossing's
  edge ``:C_cK``.

The two agree but for what the definitions differ in: the label box's centre lies half a body length behind
SUMO's person position (its front, as for vehicles), so a pedestrian who reaches or leaves a crossing in the
first or the last frame of a recording may fall on one side only. The counts are distinct pedestrians over the
recording (the frames' time span), per crossing; :func:`crossing_table` puts both side by side, and
:func:`cycle_table` per signal cycle (a pedestrian counts in the cycle of the SUMO time it is first on the
crossing; cycle ``c`` spans ``[c T, (c + 1) T)`` with ``T`` the signal program's cycle, from ``t = 0``).

* **the twin**: the tracked pedestrians of the fused twin (:func:`twin_crossing_table`): distinct track ids whose
  box centre is on the crossing in some frame, against SUMO's count over the same frames (a fragmented track
  counts twice, a missed person not at all).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sumolib

from roadside.config import RigConfig
from roadside.detections.state import TwinState
from roadside.geometry import transform_boxes
from roadside.kitti.dataset import KittiDataset
from roadside.rig import lidar_to_world
from roadside.sim.network import ARMS, JUNCTION_ID
from roadside.sim.outputs import FcdPersons, SumoOutputError
from roadside.sim.traffic import sumo_output_time


@dataclass(frozen=True)
class Crossing:
    """One crossing: SUMO ``edge`` id (``:C_c0``), the ``arm`` whose road it crosses, its ``(4, 2)`` corners."""

    edge: str
    arm: str
    corners: np.ndarray

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """``(N,)`` bool, world points ``(N, 2)`` inside the crossing's rectangle."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        a, b, d = self.corners[0], self.corners[1], self.corners[3]
        u, v = b - a, d - a
        rel = xy - a
        s, t = rel @ u / (u @ u), rel @ v / (v @ v)
        return (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)


def read_crossings(net_file: str | Path) -> tuple[Crossing, ...]:
    """The junction's crossings from a ``.net.xml``, in edge-id order; ValueError naming the file without any."""
    path = Path(net_file)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such SUMO network")
    net = sumolib.net.readNet(str(path), withInternal=True, withPedestrianConnections=True)
    out = []
    for edge in net.getEdges(withInternal=True):
        if edge.getFunction() != "crossing" or not edge.getID().startswith(f":{JUNCTION_ID}_c"):
            continue
        lane = edge.getLanes()[0]
        shape = np.asarray(lane.getShape(), dtype=np.float64)[:, :2]
        a, b = shape[0], shape[-1]
        along = (b - a) / np.linalg.norm(b - a)
        side = np.array([-along[1], along[0]]) * lane.getWidth() / 2
        corners = np.stack([a - side, b - side, b + side, a + side])
        mid = (a + b) / 2
        arm = max(ARMS, key=lambda k: float(np.dot(mid, ARMS[k])))  # the arm on whose side of the junction it lies
        out.append(Crossing(edge.getID(), arm, corners))
    if not out:
        raise ValueError(f"{path}: the junction has no pedestrian crossing")
    return tuple(sorted(out, key=lambda c: c.edge))


def signal_cycle_s(tls_file: str | Path) -> float:
    """The cycle of a scenario's signal program (``scenario_III.tls.xml``): the sum of its phases, seconds."""
    import xml.etree.ElementTree as ET

    path = Path(tls_file)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no signal program")
    phases = ET.parse(path).getroot().findall("tlLogic/phase")
    if not phases:
        raise ValueError(f"{path}: the signal program has no phase")
    return float(sum(float(p.get("duration")) for p in phases))


def truth_crossing_users(dataset: KittiDataset, frame_ids: list[str], crossings: tuple[Crossing, ...],
                         rig: RigConfig, step_length_s: float = 0.05) -> dict[str, dict[str, float]]:
    """``crossing edge -> {SUMO id: first SUMO time on it}`` of the labelled pedestrians whose box centre is on the
    crossing in some frame (times as SUMO's outputs label the frame's state)."""
    to_world = lidar_to_world(rig)
    users: dict[str, dict[str, float]] = {c.edge: {} for c in crossings}
    for fid in frame_ids:
        labels = dataset.labels(fid, "velo")
        keep = np.flatnonzero(labels.type == "Pedestrian")
        if not len(keep):
            continue
        meta = dataset.meta(fid)
        t = sumo_output_time(meta.time_s, step_length_s)
        boxes = transform_boxes(labels.select(keep).lidar_boxes(dataset.calib(fid).Tr_velo_to_cam), to_world)
        for c in crossings:
            for i in keep[c.contains(boxes[:, :2])]:
                users[c.edge].setdefault(str(meta.track_id[i]), t)
    return users


def sumo_crossing_users(persons: FcdPersons, times_s: np.ndarray,
                        crossings: tuple[Crossing, ...]) -> dict[str, dict[str, float]]:
    """``crossing edge -> {person id: first time}`` SUMO's fcd puts on the crossing's edge at one of ``times_s``."""
    at = np.isin(np.round(persons.time_s, 6), np.round(np.asarray(times_s, dtype=np.float64), 6))
    out: dict[str, dict[str, float]] = {}
    for c in crossings:
        rows = np.flatnonzero(at & (persons.edge == c.edge))
        users: dict[str, float] = {}
        for r in rows[np.argsort(persons.time_s[rows], kind="stable")]:
            users.setdefault(str(persons.id[r]), float(persons.time_s[r]))
        out[c.edge] = users
    return out


def _frame_times(dataset: KittiDataset, frame_ids: list[str], persons: FcdPersons, step_length_s: float) -> np.ndarray:
    if not frame_ids:
        raise ValueError(f"{dataset.root}: no frames to count pedestrians over")
    times = np.array([sumo_output_time(dataset.meta(f).time_s, step_length_s) for f in frame_ids])
    if not np.isin(np.round(times, 6), np.round(persons.time_s, 6)).any() and len(persons.time_s):
        raise SumoOutputError(f"{dataset.root}: SUMO's fcd has no persons at the frames' times "
                              f"({times[0]:g} .. {times[-1]:g} s)")
    return times


def crossing_table(dataset: KittiDataset, frame_ids: list[str], persons: FcdPersons, crossings: tuple[Crossing, ...],
                   rig: RigConfig, step_length_s: float) -> list[dict]:
    """Per crossing: ``edge``, ``arm``, pedestrians from the ground truth and from SUMO, their difference and the
    pedestrians only one side has (ids), over the frames ``frame_ids`` (one recording)."""
    times = _frame_times(dataset, frame_ids, persons, step_length_s)
    truth = truth_crossing_users(dataset, frame_ids, crossings, rig, step_length_s)
    sumo = sumo_crossing_users(persons, times, crossings)
    rows = []
    for c in crossings:
        t, s = set(truth[c.edge]), set(sumo[c.edge])
        rows.append({"crossing": c.edge, "arm": c.arm, "truth": len(t), "sumo": len(s), "difference": len(t) - len(s),
                     "truth_only": sorted(t - s), "sumo_only": sorted(s - t)})
    return rows


def cycle_table(dataset: KittiDataset, frame_ids: list[str], persons: FcdPersons, crossings: tuple[Crossing, ...],
                rig: RigConfig, step_length_s: float, cycle_s: float) -> list[dict]:
    """Per crossing and signal cycle the recording reaches: pedestrians first on it in that cycle, from the ground
    truth and from SUMO (``crossing``, ``arm``, ``cycle``, ``truth``, ``sumo``, ``difference``)."""
    if not cycle_s > 0:
        raise ValueError(f"signal cycle must be positive, got {cycle_s}")
    times = _frame_times(dataset, frame_ids, persons, step_length_s)
    truth = truth_crossing_users(dataset, frame_ids, crossings, rig, step_length_s)
    sumo = sumo_crossing_users(persons, times, crossings)
    cycles = np.unique(np.floor(times / cycle_s).astype(int))
    rows = []
    for c in crossings:
        t = np.floor(np.array(list(truth[c.edge].values()), dtype=np.float64) / cycle_s)
        s = np.floor(np.array(list(sumo[c.edge].values()), dtype=np.float64) / cycle_s)
        for k in cycles:
            nt, ns = int((t == k).sum()), int((s == k).sum())
            rows.append({"crossing": c.edge, "arm": c.arm, "cycle": int(k), "truth": nt, "sumo": ns,
                         "difference": nt - ns})
    return rows


def twin_crossing_users(states: Sequence[TwinState], crossings: tuple[Crossing, ...],
                        step_length_s: float = 0.05) -> dict[str, dict[int, float]]:
    """``crossing edge -> {track id: first SUMO time on it}`` of the twin's pedestrian tracks: a tracked object of
    type ``Pedestrian`` (confirmed, or coasting: a person hidden mid-crossing still uses it) whose box centre (world
    frame) is on the crossing in some frame of ``states`` (one tracked sequence, in time order)."""
    users: dict[str, dict[int, float]] = {c.edge: {} for c in crossings}
    for state in states:
        keep = np.flatnonzero((np.asarray(state.types, dtype=str) == "Pedestrian") & (state.track_id >= 0)
                              & np.isin(state.track_status, ("confirmed", "coasting")))
        if not len(keep):
            continue
        t = sumo_output_time(state.time_s, step_length_s)
        for c in crossings:
            for i in keep[c.contains(state.boxes[keep, :2])]:
                users[c.edge].setdefault(int(state.track_id[i]), t)
    return users


def twin_crossing_table(states: Sequence[TwinState], persons: FcdPersons, crossings: tuple[Crossing, ...],
                        step_length_s: float, cycle_s: float | None = None) -> list[dict]:
    """The twin's pedestrians per crossing (:func:`twin_crossing_users`) against SUMO's fcd at the states' times:
    ``crossing``, ``arm``, ``twin``, ``sumo``, ``difference``; with ``cycle_s``, per crossing and signal cycle
    (a pedestrian, or a track, counts in the cycle of its first time on the crossing)."""
    if not states:
        raise ValueError("no twin states to count pedestrians over")
    times = np.array([sumo_output_time(s.time_s, step_length_s) for s in states])
    twin = twin_crossing_users(states, crossings, step_length_s)
    sumo = sumo_crossing_users(persons, times, crossings)
    rows = []
    for c in crossings:
        if cycle_s is None:
            nt, ns = len(twin[c.edge]), len(sumo[c.edge])
            rows.append({"crossing": c.edge, "arm": c.arm, "twin": nt, "sumo": ns, "difference": nt - ns})
            continue
        tk = np.floor(np.array(list(twin[c.edge].values()), dtype=np.float64) / cycle_s)
        sk = np.floor(np.array(list(sumo[c.edge].values()), dtype=np.float64) / cycle_s)
        for k in np.unique(np.floor(times / cycle_s).astype(int)):
            nt, ns = int((tk == k).sum()), int((sk == k).sum())
            rows.append({"crossing": c.edge, "arm": c.arm, "cycle": int(k), "twin": nt, "sumo": ns,
                         "difference": nt - ns})
    return rows
