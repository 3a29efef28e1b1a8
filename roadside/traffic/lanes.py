"""The road as lanes: map-match world points to the vehicle lane they are on, read from the SUMO network.

:class:`RoadMap` reads the intersection's ``.net.xml`` with ``sumolib.net.readNet`` (internal junction
lanes included) and finds, for each world point, the nearest vehicle lane (one a passenger car may use;
sidewalks and crossings are left out) within ``radius_m`` of its centre line, by sumolib's
``getNeighboringLanes``. A match gives the lane and its edge, the position along the lane from its start
(metres, the perpendicular foot on the centre line, clamped to ``[0, length]``) and the lane's length, so
an approach lane's stop line is at ``pos_m == length_m``.

Edges follow :mod:`roadside.sim.network`: ``X2C`` comes in from arm ``X`` (an *approach*), ``C2Y`` goes
out to arm ``Y`` (an *exit*); the junction's internal lanes (ids starting with ``:``) are ``junction``.
:func:`edge_role` reads arm and direction off the id.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sumolib

from roadside.sim.network import ARMS, JUNCTION_ID

#: Roles of an edge: into the junction, out of it, inside it; ``""`` for no lane.
ROLES = ("in", "out", "junction", "")


def edge_role(edge: str) -> tuple[str, str]:
    """``(arm, role)`` of an edge id: ``("N", "in")`` for ``N2C``, ``("E", "out")`` for ``C2E``,
    ``("", "junction")`` for an internal edge (``:C_3``), ``("", "")`` for anything else (or ``""``).

    >>> edge_role("N2C"), edge_role("C2E"), edge_role(":C_3"), edge_role("")
    (('N', 'in'), ('E', 'out'), ('', 'junction'), ('', ''))
    """
    if edge.startswith(":"):
        return "", "junction"
    a, sep, b = edge.partition("2")
    if sep and b == JUNCTION_ID and a in ARMS:
        return a, "in"
    if sep and a == JUNCTION_ID and b in ARMS:
        return b, "out"
    return "", ""


def lane_edge(lane: str) -> str:
    """Edge id of a lane id (``"N2C_1"`` -> ``"N2C"``; ``""`` stays ``""``)."""
    return lane.rsplit("_", 1)[0] if lane else ""


@dataclass(frozen=True)
class LaneMatch:
    """Where N world points lie on the road; unmatched points have ``lane == ""`` and NaN numbers.

    Attributes:
        lane: ``(N,)`` str lane id.
        edge: ``(N,)`` str edge id.
        pos_m: ``(N,)`` metres along the lane from its start.
        length_m: ``(N,)`` the lane's length, metres.
        dist_m: ``(N,)`` distance of the point from the lane's centre line, metres.
    """

    lane: np.ndarray
    edge: np.ndarray
    pos_m: np.ndarray
    length_m: np.ndarray
    dist_m: np.ndarray

    def __len__(self) -> int:
        return int(len(self.lane))

    @property
    def arm(self) -> np.ndarray:
        """``(N,)`` str arm of the edge (``""`` inside the junction or unmatched)."""
        return np.array([edge_role(e)[0] for e in self.edge], dtype="<U1")

    @property
    def role(self) -> np.ndarray:
        """``(N,)`` str, one of :data:`ROLES`."""
        return np.array([edge_role(e)[1] for e in self.edge], dtype="<U8")

    @property
    def to_stop_line_m(self) -> np.ndarray:
        """``(N,)`` metres from the point to its lane's end (the stop line on an approach lane)."""
        return self.length_m - self.pos_m


class RoadMap:
    """The vehicle lanes of a SUMO network, for map matching.

    Args:
        net_file: the ``.net.xml`` (e.g. ``<sequence set>/sumo/intersection.net.xml``).
        radius_m: a point farther than this from every lane centre line is unmatched (default 2.5 m: a
            3.5 m lane's half width plus a metre of position error, under the 3.5 m to the next lane).
    """

    def __init__(self, net_file: str | Path, radius_m: float = 2.5):
        if radius_m <= 0:
            raise ValueError(f"radius_m must be positive, got {radius_m}")
        self.net_file = Path(net_file)
        self.radius_m = float(radius_m)
        self.net = sumolib.net.readNet(str(net_file), withInternal=True)

    def lane_length(self, lane: str) -> float:
        return float(self.net.getLane(lane).getLength())

    def approach_lanes(self, arm: str) -> list[str]:
        """Vehicle lane ids of the approach from ``arm`` (edge ``X2C``), right-most first."""
        edge = self.net.getEdge(f"{arm}2{JUNCTION_ID}")
        return [lane.getID() for lane in edge.getLanes() if lane.allows("passenger")]

    def match_one(self, x: float, y: float) -> tuple[str, float, float, float]:
        """``(lane id, pos m, length m, distance m)`` of the nearest vehicle lane, or ``("", nan, nan, nan)``."""
        with warnings.catch_warnings():  # without the rtree module sumolib searches every lane, and says so
            warnings.simplefilter("ignore", UserWarning)
            found = self.net.getNeighboringLanes(float(x), float(y), self.radius_m, includeJunctions=False)
        found = [(lane, d) for lane, d in found if lane.allows("passenger")]
        if not found:
            return "", np.nan, np.nan, np.nan
        lane, dist = min(found, key=lambda item: (item[1], item[0].getID()))
        pos, _ = lane.getClosestLanePosAndDist((float(x), float(y)))
        length = float(lane.getLength())
        return lane.getID(), float(np.clip(pos, 0.0, length)), length, float(dist)

    def match(self, xy: np.ndarray) -> LaneMatch:
        """Map-match ``(N, 2)`` world points (metres) to lanes; see :class:`LaneMatch`."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        rows = [self.match_one(x, y) if np.isfinite(x) and np.isfinite(y) else ("", np.nan, np.nan, np.nan)
                for x, y in xy]
        lanes = np.array([r[0] for r in rows], dtype=object).astype(str) if rows else np.zeros(0, dtype="<U1")
        num = np.array([r[1:] for r in rows], dtype=np.float64).reshape(-1, 3)
        return LaneMatch(lane=lanes, edge=np.array([lane_edge(s) for s in lanes], dtype=str).reshape(-1),
                         pos_m=num[:, 0], length_m=num[:, 1], dist_m=num[:, 2])
