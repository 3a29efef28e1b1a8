"""SUMO's vehicles as boxes: the fcd's front-bumper poses with their vTypes' sizes, and the fcd as a perfect tracker.

``fcd.xml`` gives each vehicle's front-bumper centre, compass angle, speed and lane at SUMO's output times
(:mod:`roadside.sim.outputs`); the size of each vehicle is that of its vType in the scenario's
``.rou.xml`` (:func:`vtype_sizes`). :func:`fcd_boxes` turns fcd rows into world boxes with
:func:`roadside.sim.traffic.sumo_pose_to_box`. :func:`perfect_states` writes SUMO's own vehicles as the
states a flawless tracker would give (track ids kept across frames, velocity exact): the twin-side
measures on them must agree with the SUMO-side ones, which is what the tests check.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from roadside.detections.state import TwinState
from roadside.sim.outputs import Fcd, SumoOutputError
from roadside.sim.traffic import sumo_output_time, sumo_pose_to_box


def vtype_sizes(route_file: str | Path) -> dict[str, tuple[float, float, float]]:
    """``vType id -> (length, width, height)`` metres of a ``.rou.xml``; SumoOutputError naming the file."""
    path = Path(route_file)
    if not path.is_file():
        raise SumoOutputError(f"{path}: route file does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise SumoOutputError(f"{path}: not well-formed XML ({err})") from None
    sizes = {}
    for vt in root.iter("vType"):
        try:
            sizes[vt.attrib["id"]] = (float(vt.attrib["length"]), float(vt.attrib["width"]),
                                      float(vt.attrib.get("height", "1.5")))
        except (KeyError, ValueError) as err:
            raise SumoOutputError(f"{path}: vType {vt.attrib.get('id')!r} without a usable size ({err})") from None
    return sizes


def fcd_boxes(fcd: Fcd, rows: np.ndarray, sizes: dict[str, tuple[float, float, float]]) -> np.ndarray:
    """``(R, 7)`` world boxes ``(x, y, z, l, w, h, yaw)`` (metres, radians ccw from east) of fcd ``rows``."""
    rows = np.asarray(rows, dtype=np.int64)
    try:
        lwh = np.array([sizes[str(t)] for t in fcd.vtype[rows]], dtype=np.float64).reshape(-1, 3)
    except KeyError as err:
        raise SumoOutputError(f"fcd vehicle of vType {err} not in the route file's vTypes") from None
    front = np.stack([fcd.x[rows], fcd.y[rows]], -1).reshape(-1, 2)
    centre, yaw = sumo_pose_to_box(front, fcd.angle_deg[rows], lwh[:, 0])
    return np.concatenate([centre, lwh[:, 2:3] / 2, lwh, yaw.reshape(-1, 1)], axis=1)


def fcd_velocity(fcd: Fcd, rows: np.ndarray) -> np.ndarray:
    """``(R, 2)`` world velocity ``(vx, vy)`` m/s of fcd ``rows``: speed along the compass heading."""
    angle = np.radians(fcd.angle_deg[rows])
    return fcd.speed_mps[rows, None] * np.stack([np.sin(angle), np.cos(angle)], -1)


def perfect_states(fcd: Fcd, sizes: dict[str, tuple[float, float, float]], frame_times_s: Sequence[float],
                   step_length_s: float) -> list[TwinState]:
    """SUMO's vehicles as a flawless tracker's states, one per frame time (a frame's ``meta.time_s``).

    Each vehicle is a ``confirmed`` track with a fixed integer id (its rank among the fcd's sorted ids),
    the fcd's box and velocity at the frame's SUMO output time; ``source`` is ``matched``.
    """
    ids = {v: k for k, v in enumerate(sorted(set(fcd.id.tolist())))}
    out = []
    for k, t in enumerate(frame_times_s):
        rows = fcd.at(sumo_output_time(float(t), step_length_s))
        n = len(rows)
        boxes = fcd_boxes(fcd, rows, sizes)
        out.append(TwinState(
            frame_id=f"{k:06d}", time_s=float(t), ids=np.arange(n, dtype=np.int64),
            types=np.full(n, "vehicle", dtype="<U16"), sources=np.full(n, "matched", dtype="<U8"), boxes=boxes,
            scores=np.ones(n), lidar_scores=np.ones(n), camera_scores=np.ones(n),
            cameras=np.full(n, -1, dtype=np.int64), bbox=np.full((n, 4), np.nan),
            lidar_index=np.full(n, -1, dtype=np.int64), camera_index=np.full(n, -1, dtype=np.int64),
            track_id=np.array([ids[str(v)] for v in fcd.id[rows]], dtype=np.int64),
            velocity=fcd_velocity(fcd, rows).reshape(n, 2), age=np.zeros(n),
            track_status=np.full(n, "confirmed", dtype="<U10")))
    return out
