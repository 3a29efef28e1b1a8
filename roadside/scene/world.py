"""The static 3D world of the intersection: roads from the SUMO network, city blocks, furniture.

``build_world(net_file, traffic, seed)`` reads the road layout from SUMO's ``.net.xml`` (so the
asphalt, sidewalks and crossings are exactly where SUMO simulates them) and adds what SUMO does not
know: markings, kerbs, lawns, buildings with windows, trees, street lights, signals and signs.
Every part is a trimesh in the world frame (x east, y north, z up, metres) with one
:class:`~roadside.scene.materials.Material` (render colour, LiDAR reflectivity). The renderer and
the LiDAR use the same triangles through :meth:`World.arrays`.

>>> import tempfile
>>> from roadside.config import TrafficConfig
>>> from roadside.sim.network import build_network
>>> net = build_network(TrafficConfig(), tempfile.mkdtemp()).net
>>> world = build_world(net, TrafficConfig(), seed=0)
>>> sorted({p.name for p in world.parts})[:4]
['building_000', 'building_001', 'building_002', 'building_003']
>>> world.arrays().faces.shape[1]
3
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from roadside.config import TrafficConfig
from roadside.scene import blocks, furniture, roads
from roadside.scene.layout import RoadLayout, read_layout
from roadside.scene.meshkit import Part, PartCollector


@dataclass(frozen=True)
class WorldStyle:
    """How the world beyond SUMO's network looks (not part of the paper's set-up)."""

    margin_m: float = 60.0  # the world reaches this far past the arms' ends
    blocks: blocks.BlockStyle = field(default_factory=blocks.BlockStyle)
    street_lights: bool = True
    trees: bool = True


@dataclass(frozen=True)
class WorldArrays:
    """All static triangles of the world in one set of arrays (what the sensors consume).

    Attributes:
        vertices: ``(V, 3)`` float32 world frame, metres.
        faces: ``(F, 3)`` int32 vertex indices, counter-clockwise seen from outside.
        vertex_normals: ``(V, 3)`` float32 unit normals.
        vertex_colors: ``(V, 3)`` float32 RGB in [0, 1] (the material colour of the vertex's part).
        face_reflectivity: ``(F,)`` float32 LiDAR reflectivity in [0, 1].
        face_part: ``(F,)`` int32 index into ``World.parts``.
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_normals: np.ndarray
    vertex_colors: np.ndarray
    face_reflectivity: np.ndarray
    face_part: np.ndarray


@dataclass(frozen=True, eq=False)
class World:
    """The static world: ``parts`` (one material each), the road ``layout`` it was built from,
    ``extent_m`` (the world spans ``[-extent_m, extent_m]`` in x and y) and the ``seed``."""

    parts: tuple[Part, ...]
    layout: RoadLayout
    extent_m: float
    seed: int
    kerb_height_m: float = roads.KERB_HEIGHT_M

    @cached_property
    def _arrays(self) -> WorldArrays:
        verts, faces, normals, colors, refl, part_ids = [], [], [], [], [], []
        offset = 0
        for i, part in enumerate(self.parts):
            m = part.mesh
            verts.append(np.asarray(m.vertices, dtype=np.float32))
            faces.append(np.asarray(m.faces, dtype=np.int64) + offset)
            normals.append(np.asarray(m.vertex_normals, dtype=np.float32))
            rgb = np.broadcast_to(np.asarray(part.material.color, dtype=np.float32), (len(m.vertices), 3))
            if part.tint is not None:
                rgb = np.clip(rgb * np.asarray(part.tint, dtype=np.float32)[:, None], 0.0, 1.0)
            colors.append(rgb)
            refl.append(np.full(len(m.faces), part.material.reflectivity, dtype=np.float32))
            part_ids.append(np.full(len(m.faces), i, dtype=np.int32))
            offset += len(m.vertices)
        return WorldArrays(np.concatenate(verts), np.concatenate(faces).astype(np.int32), np.concatenate(normals),
                           np.ascontiguousarray(np.concatenate(colors)), np.concatenate(refl), np.concatenate(part_ids))

    def arrays(self) -> WorldArrays:
        """The merged triangles of all parts (computed once)."""
        return self._arrays

    def part_names(self) -> list[str]:
        return [p.name for p in self.parts]

    def select(self, *prefixes: str) -> list[Part]:
        """The parts whose names start with any of ``prefixes``."""
        return [p for p in self.parts if p.name.startswith(prefixes)]

    @property
    def num_triangles(self) -> int:
        return int(sum(len(p.mesh.faces) for p in self.parts))


def build_world(net_file: str | Path, traffic: TrafficConfig, seed: int, style: WorldStyle = WorldStyle()) -> World:
    """Build the static world of a SUMO intersection network.

    Args:
        net_file: the ``.net.xml`` written by :func:`roadside.sim.network.build_network`.
        traffic: its configuration (the arm length sets how far the world reaches).
        seed: the only source of variation (buildings, trees); the same seed builds the same world.
        style: ranges the city is drawn from.

    Raises:
        FileNotFoundError: ``net_file`` does not exist.
        ValueError: the network is not a single signalised junction with axis-aligned arms.
    """
    layout = read_layout(net_file)
    far = max(float(np.abs(p).max()) for p in layout.dead_ends.values()) if layout.dead_ends else traffic.arm_length_m
    extent = max(far, traffic.arm_length_m) + style.margin_m
    rng = np.random.default_rng(seed)
    col = PartCollector()
    roads.add_road(col, layout, extent, seed)
    roads.add_markings(col, layout, extent)
    roads.add_sidewalks(col, layout, extent)
    corner_blocks = blocks.corner_blocks(layout, extent)
    blocks.add_lawns(col, corner_blocks, seed)
    footprints = blocks.add_buildings(col, corner_blocks, style.blocks, rng)
    if style.trees:
        blocks.add_trees(col, corner_blocks, style.blocks, rng, footprints)
    furniture.add_signals(col, layout)
    if style.street_lights:
        furniture.add_street_lights(col, layout, extent)
    furniture.add_signs(col, layout)
    return World(parts=tuple(col.parts()), layout=layout, extent_m=extent, seed=int(seed))
