"""Turning movements: which way each vehicle went through the junction, counted per approach, twin vs SUMO.

A vehicle's **movement** follows from its entry arm (the approach ``X2C`` it came in on) and its exit arm
(the exit ``C2Y`` it left by), from the arms' unit directions (:data:`roadside.sim.network.ARMS`): it
travels ``-ARMS[X]`` on the approach and ``+ARMS[Y]`` on the exit; the turn's sign (``z`` of the cross
product) says left (counter-clockwise) or right, and straight on is ``through``; leaving by the arm it
came from is a ``uturn`` (right-hand traffic: from ``N`` to ``E`` is a left turn).

A trajectory counts when its edges, in time order, go from an approach to a later exit within the
sequence (:func:`trajectory_movement`; runs of fewer than ``min_frames`` frames on one edge are dropped
first, so a single mis-matched frame does not make a movement). Both sides use the same rule:

* the **twin**: each track (``confirmed`` or ``coasting``), its front bumper map-matched to a lane by
  :class:`roadside.traffic.lanes.RoadMap` (SUMO assigns a vehicle's lane by its front bumper too);
* **SUMO**: each vehicle of ``fcd.xml`` within the sequence's time window, on SUMO's own lanes.

Counts are ``(4, 4)`` arrays, approach (rows, :data:`APPROACHES`) x movement (columns,
:data:`MOVEMENTS`); the flow is ``count * 3600 / duration_s`` vehicles per hour.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from roadside.detections.state import TWIN_STATUSES, TwinState
from roadside.sim.network import ARMS
from roadside.sim.outputs import Fcd
from roadside.traffic.lanes import RoadMap, edge_role, lane_edge

#: Approaches (entry arms), the rows of a count matrix.
APPROACHES = tuple(ARMS)
#: Movements, the columns of a count matrix.
MOVEMENTS = ("left", "through", "right", "uturn")
#: Below this speed (m/s) a track's heading is its box yaw, above it the direction of its velocity.
HEADING_MIN_SPEED_MPS = 1.0


def movement(entry_arm: str, exit_arm: str) -> str:
    """The movement from approach ``entry_arm`` to exit ``exit_arm`` (right-hand traffic).

    >>> movement("N", "E"), movement("N", "S"), movement("N", "W"), movement("N", "N")
    ('left', 'through', 'right', 'uturn')
    """
    if entry_arm not in ARMS or exit_arm not in ARMS:
        raise ValueError(f"unknown arm in {entry_arm!r} -> {exit_arm!r} (known: {', '.join(ARMS)})")
    din = -np.asarray(ARMS[entry_arm])
    dout = np.asarray(ARMS[exit_arm])
    cross = din[0] * dout[1] - din[1] * dout[0]
    dot = float(din @ dout)
    if cross > 0.5:
        return "left"
    if cross < -0.5:
        return "right"
    return "through" if dot > 0 else "uturn"


def _drop_short_runs(edges: Sequence[str], min_frames: int) -> list[str]:
    out, i = [], 0
    while i < len(edges):
        j = i
        while j < len(edges) and edges[j] == edges[i]:
            j += 1
        if j - i >= min_frames:
            out.extend(edges[i:j])
        i = j
    return out


def trajectory_movement(edges: Sequence[str], min_frames: int = 2) -> tuple[str, str] | None:
    """``(entry arm, exit arm)`` of one time-ordered sequence of edge ids (``""`` unmatched), or None.

    The exit is the first exit edge that follows an approach; the entry the last approach before it.

    >>> trajectory_movement(["N2C", "N2C", ":C_1", ":C_1", "C2S", "C2S"])
    ('N', 'S')
    >>> trajectory_movement(["N2C", "N2C", "C2N", "C2S", "C2S"])  # the one frame on C2N is dropped
    ('N', 'S')
    >>> trajectory_movement(["C2S", "C2S", "N2C", "N2C"]) is None  # exit before the approach
    True
    """
    kept = _drop_short_runs(list(edges), max(1, int(min_frames)))
    entry = ""
    for edge in kept:
        arm, role = edge_role(edge)
        if role == "in":
            entry = arm
        elif role == "out" and entry:
            return entry, arm
    return None


def count_movements(pairs: Iterable[tuple[str, str]]) -> np.ndarray:
    """``(4, 4)`` int counts of ``(entry, exit)`` pairs: rows :data:`APPROACHES`, columns :data:`MOVEMENTS`."""
    counts = np.zeros((len(APPROACHES), len(MOVEMENTS)), dtype=np.int64)
    for entry, exit_ in pairs:
        counts[APPROACHES.index(entry), MOVEMENTS.index(movement(entry, exit_))] += 1
    return counts


def front_points(state: TwinState) -> np.ndarray:
    """``(N, 2)`` world metres: each box's front bumper centre, ``centre + l / 2 * heading``.

    The heading is the velocity's direction where the track moves at :data:`HEADING_MIN_SPEED_MPS` or
    more (a detector's yaw may be off by half a turn), else the box yaw.
    """
    boxes = state.boxes
    speed = state.speed
    moving = np.isfinite(speed) & (speed >= HEADING_MIN_SPEED_MPS)
    heading = np.where(moving, state.heading, boxes[:, 6])
    half = boxes[:, 3] / 2
    return boxes[:, :2] + half[:, None] * np.stack([np.cos(heading), np.sin(heading)], -1)


def twin_edges(states: Sequence[TwinState], road: RoadMap) -> dict[int, list[str]]:
    """``track id -> edge ids in time order`` of the twin's tracks (:data:`TWIN_STATUSES`), front bumper matched."""
    out: dict[int, list[tuple[float, str]]] = {}
    for state in states:
        keep = np.isin(state.track_status, TWIN_STATUSES) & (state.track_id >= 0)
        if not keep.any():
            continue
        sub = state.select(keep)
        match = road.match(front_points(sub))
        for tid, edge in zip(sub.track_id, match.edge):
            out.setdefault(int(tid), []).append((state.time_s, str(edge)))
    return {k: [e for _, e in sorted(v, key=lambda r: r[0])] for k, v in out.items()}


def sumo_edges(fcd: Fcd, begin_s: float, end_s: float, tol: float = 1e-6) -> dict[str, list[str]]:
    """``vehicle id -> edge ids in time order`` of SUMO's vehicles with fcd rows in ``[begin_s, end_s]`` (SUMO times)."""
    rows = np.flatnonzero((fcd.time_s >= begin_s - tol) & (fcd.time_s <= end_s + tol))
    rows = rows[np.lexsort((fcd.time_s[rows], fcd.id[rows]))]
    out: dict[str, list[str]] = {}
    for r in rows:
        out.setdefault(str(fcd.id[r]), []).append(lane_edge(str(fcd.lane[r])))
    return out


def movements_of(edges: dict, min_frames: int = 2) -> dict:
    """``vehicle -> (entry arm, exit arm)`` of every trajectory of ``edges`` that made a movement."""
    out = {}
    for key, seq in edges.items():
        pair = trajectory_movement(seq, min_frames)
        if pair is not None:
            out[key] = pair
    return out


def ape(twin: np.ndarray, sumo: np.ndarray) -> np.ndarray:
    """Absolute percentage error per cell, ``100 |twin - sumo| / sumo``; NaN where SUMO counted none.

    >>> ape(np.array([9, 0, 3]), np.array([10, 0, 0])).tolist()
    [10.0, nan, nan]
    """
    twin, sumo = np.asarray(twin, dtype=np.float64), np.asarray(sumo, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(sumo > 0, 100.0 * np.abs(twin - sumo) / np.where(sumo > 0, sumo, 1.0), np.nan)


def overall_ape(twin: np.ndarray, sumo: np.ndarray) -> float:
    """Overall absolute percentage error, ``100 * sum |twin - sumo| / sum sumo`` over all cells (NaN if SUMO
    counted nothing): every miscounted vehicle weighs the same, whatever its cell.

    >>> overall_ape(np.array([[9, 2], [0, 1]]), np.array([[10, 0], [0, 0]]))
    40.0
    """
    twin, sumo = np.asarray(twin, dtype=np.float64), np.asarray(sumo, dtype=np.float64)
    total = float(sumo.sum())
    return 100.0 * float(np.abs(twin - sumo).sum()) / total if total > 0 else float("nan")


def flow_vph(counts: np.ndarray, duration_s: float) -> np.ndarray:
    """Vehicles per hour of counts over ``duration_s`` seconds (NaN for a zero duration)."""
    counts = np.asarray(counts, dtype=np.float64)
    return counts * 3600.0 / duration_s if duration_s > 0 else np.full_like(counts, np.nan)


@dataclass(frozen=True)
class MovementCounts:
    """Movement counts of the twin and of SUMO over some sequences.

    Attributes:
        twin, sumo: ``(4, 4)`` int, rows :data:`APPROACHES`, columns :data:`MOVEMENTS`.
        duration_s: the sequences' total duration, seconds.
    """

    twin: np.ndarray
    sumo: np.ndarray
    duration_s: float

    @property
    def ape(self) -> np.ndarray:
        return ape(self.twin, self.sumo)

    @property
    def overall_ape(self) -> float:
        return overall_ape(self.twin, self.sumo)

    def __add__(self, other: "MovementCounts") -> "MovementCounts":
        return MovementCounts(self.twin + other.twin, self.sumo + other.sumo, self.duration_s + other.duration_s)

    @classmethod
    def zero(cls) -> "MovementCounts":
        z = np.zeros((len(APPROACHES), len(MOVEMENTS)), dtype=np.int64)
        return cls(z, z.copy(), 0.0)

    def rows(self) -> list[dict]:
        """One row per approach and movement: counts, flows (veh/h) and the cell's APE (percent)."""
        a, ft, fs = self.ape, flow_vph(self.twin, self.duration_s), flow_vph(self.sumo, self.duration_s)
        return [{"approach": arm, "movement": mv, "twin": int(self.twin[i, j]), "sumo": int(self.sumo[i, j]),
                 "twin_vph": float(ft[i, j]), "sumo_vph": float(fs[i, j]), "ape_pct": float(a[i, j])}
                for i, arm in enumerate(APPROACHES) for j, mv in enumerate(MOVEMENTS)]


def sequence_movements(states: Sequence[TwinState], fcd: Fcd, road: RoadMap, begin_s: float, end_s: float,
                       duration_s: float, min_frames: int = 2) -> MovementCounts:
    """Counts of one sequence: the twin's tracks vs SUMO's vehicles in ``[begin_s, end_s]`` (SUMO times)."""
    twin = movements_of(twin_edges(states, road), min_frames)
    sumo = movements_of(sumo_edges(fcd, begin_s, end_s), min_frames)
    return MovementCounts(count_movements(twin.values()), count_movements(sumo.values()), float(duration_s))
