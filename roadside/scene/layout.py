"""The road layout of a SUMO ``.net.xml``: lanes, sidewalks, crossings, walking areas, junction.

The 3D world is built from this layout, so it matches what SUMO simulates by construction: the
asphalt is where SUMO's vehicle lanes and the junction are, the raised sidewalks where its
pedestrian lanes and walking areas are, the zebra stripes on its crossings.

All coordinates are SUMO's, which are the world frame (x east, y north, metres; the network is
built with ``--offset.disable-normalization`` so the junction stays at the origin).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sumolib

from roadside.scene.meshkit import clean_ring, signed_area


@dataclass(frozen=True)
class Lane:
    """One SUMO lane: ``shape`` ``(N, 2)`` centre line in travel direction, ``width`` metres."""

    id: str
    edge_id: str
    index: int
    width: float
    shape: np.ndarray
    from_node: str
    to_node: str
    turns: frozenset[str] = frozenset()  # SUMO directions of its connections: 's', 'l', 'r', 't', ...

    @property
    def direction(self) -> np.ndarray:
        """``(2,)`` unit vector of travel along the lane's first segment."""
        d = self.shape[-1] - self.shape[0]
        return d / np.linalg.norm(d)


@dataclass(frozen=True)
class RoadLayout:
    """What the world builder needs of the network.

    Attributes:
        vehicle_lanes: lanes of normal (non-internal) edges that vehicles use.
        sidewalks: pedestrian-only lanes of normal edges.
        crossings: the pedestrian crossing lanes of the junction (``:C_c0`` ...).
        walking_areas: ``(N, 2)`` polygons of the junction's walking areas (the sidewalk corners).
        junction_shape: ``(N, 2)`` polygon of the signalised junction.
        junction_id: its SUMO id.
        dead_ends: node id -> ``(2,)`` position of the arms' far ends.
        incoming_edges: ids of edges that end at the junction.
        net_file: where it was read from.
    """

    vehicle_lanes: tuple[Lane, ...]
    sidewalks: tuple[Lane, ...]
    crossings: tuple[Lane, ...]
    walking_areas: tuple[np.ndarray, ...]
    junction_shape: np.ndarray
    junction_id: str
    dead_ends: dict[str, np.ndarray]
    incoming_edges: tuple[str, ...]
    net_file: Path

    def edge_lanes(self, edge_id: str) -> list[Lane]:
        """Vehicle lanes of one edge, rightmost first (SUMO index order)."""
        return sorted((ln for ln in self.vehicle_lanes if ln.edge_id == edge_id), key=lambda ln: ln.index)

    @property
    def edge_ids(self) -> list[str]:
        return sorted({ln.edge_id for ln in self.vehicle_lanes})


def _shape(lane: "sumolib.net.lane.Lane") -> np.ndarray:
    return np.asarray(lane.getShape(), dtype=np.float64)[:, :2]


def read_layout(net_file: str | Path) -> RoadLayout:
    """Read the road layout of a netconvert ``.net.xml``.

    Raises FileNotFoundError for a missing file and ValueError naming the file when the network
    has no traffic-light junction or its arms are not along the x and y axes (the world builder
    lays out its corner blocks between axis-aligned arms).
    """
    net_file = Path(net_file)
    if not net_file.is_file():
        raise FileNotFoundError(f"{net_file}: no such SUMO network")
    net = sumolib.net.readNet(str(net_file), withInternal=True, withPedestrianConnections=True)
    junctions = [n for n in net.getNodes() if n.getType() == "traffic_light"]
    if len(junctions) != 1:
        raise ValueError(f"{net_file}: expected one traffic_light junction, found {len(junctions)}")
    junction = junctions[0]
    vehicle, sidewalks, crossings, walking = [], [], [], []
    for edge in net.getEdges(withInternal=True):
        function = edge.getFunction()
        for lane in edge.getLanes():
            normal = function == ""
            item = Lane(lane.getID(), edge.getID(), lane.getIndex(), float(lane.getWidth()), _shape(lane),
                        edge.getFromNode().getID() if normal else "", edge.getToNode().getID() if normal else "",
                        frozenset(c.getDirection() for c in lane.getOutgoing()) if normal else frozenset())
            if function == "crossing":
                crossings.append(item)
            elif function == "walkingarea":
                ring = clean_ring(item.shape)
                if len(ring) >= 3 and abs(signed_area(ring)) > 0.5:  # dead-end walking areas are degenerate
                    walking.append(ring)
            elif function == "":
                pedestrian_only = lane.allows("pedestrian") and not lane.allows("passenger")
                (sidewalks if pedestrian_only else vehicle).append(item)
    for lane in vehicle + sidewalks:
        d = lane.shape[-1] - lane.shape[0]
        if min(abs(d[0]), abs(d[1])) > 1e-3 * max(abs(d[0]), abs(d[1])) or len(lane.shape) != 2:
            raise ValueError(f"{net_file}: lane {lane.id} is not a straight lane along the x or y axis; "
                             "the world builder supports axis-aligned arms only")
    dead_ends = {n.getID(): np.asarray(n.getCoord(), dtype=np.float64)[:2]
                 for n in net.getNodes() if n.getType() == "dead_end"}
    incoming = tuple(sorted({ln.edge_id for ln in vehicle if ln.to_node == junction.getID()}))
    return RoadLayout(
        vehicle_lanes=tuple(vehicle), sidewalks=tuple(sidewalks), crossings=tuple(crossings),
        walking_areas=tuple(walking), junction_shape=clean_ring(np.asarray(junction.getShape())[:, :2]),
        junction_id=junction.getID(), dead_ends=dead_ends, incoming_edges=incoming, net_file=net_file,
    )
