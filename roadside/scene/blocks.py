"""The four corner blocks between the arms, and what stands on them: lawns, buildings, trees.

A block is the axis-aligned rectangle of one quadrant beyond the sidewalks' outer edges, out to
the world's edge. Buildings line both streets of a block with a front garden (``setback``) in
front of them; the block's corner holds a larger corner building. Everything varies with the
seeded ``rng`` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roadside.scene import materials as mat
from roadside.scene.layout import RoadLayout
from roadside.scene.meshkit import (
    PartCollector,
    concat,
    cylinder_mesh,
    ellipsoid_mesh,
    grid_mesh,
    prism_mesh,
    quad_mesh,
    smooth_noise,
)

LAWN_Z = 0.14  # just under the kerb height, so the sidewalk wins where the two overlap at corners


@dataclass(frozen=True)
class Block:
    """One quadrant: ``sx, sy`` in {-1, +1}; ``inner`` ``(2,)`` corner nearest the junction (the
    sidewalks' outer edges); ``outer`` ``(2,)`` the far corner at the world's edge."""

    sx: int
    sy: int
    inner: np.ndarray
    outer: np.ndarray

    def polygon(self) -> np.ndarray:
        (x0, y0), (x1, y1) = self.inner, self.outer
        ring = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        return ring if self.sx * self.sy > 0 else ring[::-1]


def corner_blocks(layout: RoadLayout, extent_m: float) -> list[Block]:
    """The four blocks, bounded by the outer edges of the sidewalks of the two arms beside them."""
    blocks = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            # sidewalks of the north/south arm on this side bound x; of the east/west arm bound y
            xs = [abs(ln.shape[0, 0]) + ln.width / 2 for ln in layout.sidewalks
                  if abs(ln.direction[1]) > 0.5 and np.sign(ln.shape[0, 0]) == sx and np.sign(ln.shape[0, 1]) == sy]
            ys = [abs(ln.shape[0, 1]) + ln.width / 2 for ln in layout.sidewalks
                  if abs(ln.direction[0]) > 0.5 and np.sign(ln.shape[0, 1]) == sy and np.sign(ln.shape[0, 0]) == sx]
            if not xs or not ys:
                raise ValueError(f"{layout.net_file}: no sidewalks bound the ({sx:+d}, {sy:+d}) corner block")
            blocks.append(Block(sx, sy, np.array([sx * max(xs), sy * max(ys)]), np.array([sx * extent_m, sy * extent_m])))
    return blocks


@dataclass(frozen=True)
class BlockStyle:
    """Ranges the seeded city is drawn from (metres unless noted)."""

    setback_m: tuple[float, float] = (3.0, 6.0)
    corner_size_m: tuple[float, float] = (24.0, 32.0)
    depth_m: tuple[float, float] = (12.0, 20.0)
    frontage_m: tuple[float, float] = (12.0, 30.0)
    gap_m: tuple[float, float] = (0.0, 8.0)
    floors: tuple[int, int] = (2, 12)
    floor_height_m: tuple[float, float] = (3.0, 3.6)
    tree_spacing_m: tuple[float, float] = (11.0, 17.0)
    tree_free_radius_m: float = 18.0  # no trees this close to the junction: keep the crosswalks in view


FACADE_PALETTE = np.array([
    [0.78, 0.72, 0.62], [0.70, 0.42, 0.33], [0.62, 0.62, 0.60], [0.86, 0.84, 0.80], [0.74, 0.62, 0.46],
    [0.55, 0.60, 0.66], [0.80, 0.70, 0.55], [0.58, 0.36, 0.30], [0.68, 0.68, 0.64], [0.90, 0.86, 0.74],
])


FOLIAGE_SHADES = np.array([[0.80, 0.85, 0.80], [0.90, 0.95, 0.85], [1.00, 1.00, 1.00], [1.10, 1.05, 0.90],
                           [0.95, 1.10, 1.00], [1.15, 1.10, 0.85]])


def add_lawns(col: PartCollector, blocks: list[Block], seed: int) -> None:
    """The blocks' ground: grass in 8 m cells with a patchy (+-12 %) tint."""
    for b in blocks:
        mesh = grid_mesh(b.inner[0], b.outer[0], b.inner[1], b.outer[1], LAWN_Z, 8.0)
        col.add("lawn", mat.GRASS, mesh, tint=smooth_noise(mesh[0], seed + 1, scale_m=14.0, amplitude=0.12))


def _facade_windows(p0: np.ndarray, p1: np.ndarray, height: float, floor_h: float, style: int,
                    shopfront: bool, rng: np.random.Generator) -> tuple[list, list]:
    """Window quads on the wall from ``p0`` to ``p1`` (outward normal to the right of p0 -> p1)."""
    t = (p1 - p0) / np.linalg.norm(p1 - p0)
    n = np.array([t[1], -t[0]])  # outward
    length = float(np.linalg.norm(p1 - p0))
    eps = 0.04
    windows, shops = [], []

    def quad(s0: float, s1: float, z0: float, z1: float) -> np.ndarray:
        a, b = p0 + s0 * t + eps * n, p0 + s1 * t + eps * n
        return np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1]])

    first = 1
    if shopfront:
        shops.append(quad(0.6, length - 0.6, 0.5, min(3.2, floor_h * 0.95)))
    else:
        first = 0
    n_floors = int(height // floor_h)
    if style == 0:  # ribbon windows
        for k in range(first, n_floors):
            z = k * floor_h
            windows.append(quad(0.5, length - 0.5, z + 0.9, z + floor_h - 0.5))
    else:  # punched windows on a grid
        pitch = rng.uniform(2.4, 3.4)
        win = pitch * rng.uniform(0.45, 0.65)
        count = max(1, int((length - 1.0) // pitch))
        start = (length - count * pitch) / 2 + (pitch - win) / 2
        for k in range(first, n_floors):
            z = k * floor_h
            for j in range(count):
                s0 = start + j * pitch
                windows.append(quad(s0, s0 + win, z + 0.9, z + floor_h - 0.6))
    return windows, shops


def add_building(col: PartCollector, name: str, footprint: np.ndarray, height: float, floor_h: float,
                 facade: mat.Material, street_sides: set[int], rng: np.random.Generator) -> None:
    """A box building on a counter-clockwise ``(4, 2)`` footprint with windows on its visible walls.

    ``street_sides`` are the indices ``i`` of walls ``footprint[i] -> footprint[i + 1]`` that face a
    street (they get a shopfront and windows); side walls get windows, the back wall stays plain.
    """
    col.add(name, facade, prism_mesh(footprint, 0.0, height, top=False, sides=True))
    col.add("roof", mat.ROOF, prism_mesh(footprint, 0.0, height, top=True, sides=False))
    style = int(rng.integers(0, 2))
    shop = bool(rng.random() < 0.7)
    win_quads, shop_quads = [], []
    for i in range(4):
        p0, p1 = footprint[i], footprint[(i + 1) % 4]
        front = i in street_sides
        back = (i + 2) % 4 in street_sides and not front
        if back:
            continue
        w, s = _facade_windows(p0, p1, height, floor_h, style, shop and front, rng)
        win_quads += w
        shop_quads += s
    for q in win_quads:
        col.add("windows", mat.WINDOW, quad_mesh(q))
    for q in shop_quads:
        col.add("shopfronts", mat.SHOPFRONT, quad_mesh(q))


def _rect(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    return np.array([[min(x0, x1), min(y0, y1)], [max(x0, x1), min(y0, y1)],
                     [max(x0, x1), max(y0, y1)], [min(x0, x1), max(y0, y1)]])


def _facing(ring: np.ndarray, direction: np.ndarray) -> set[int]:
    """Indices of walls of a ccw ring whose outward normal points along ``direction``."""
    out = set()
    for i in range(len(ring)):
        t = ring[(i + 1) % len(ring)] - ring[i]
        normal = np.array([t[1], -t[0]]) / np.linalg.norm(t)
        if np.dot(normal, direction) > 0.9:
            out.add(i)
    return out


def add_buildings(col: PartCollector, blocks: list[Block], style: BlockStyle, rng: np.random.Generator) -> list:
    """Buildings along both streets of every block; returns their footprints ``[(4, 2), ...]``."""
    footprints = []
    count = 0

    def building(ring: np.ndarray, faces_street: list[np.ndarray]) -> None:
        nonlocal count
        floors = int(rng.integers(style.floors[0], style.floors[1] + 1))
        floor_h = float(rng.uniform(*style.floor_height_m))
        colour = FACADE_PALETTE[rng.integers(len(FACADE_PALETTE))] * rng.uniform(0.9, 1.05)
        facade = mat.FACADE.tinted(f"facade_{count:03d}", colour)
        sides = set().union(*(_facing(ring, d) for d in faces_street))
        add_building(col, f"building_{count:03d}", ring, floors * floor_h + 0.6, floor_h, facade, sides, rng)
        footprints.append(ring)
        count += 1

    for b in blocks:
        sx, sy = b.sx, b.sy
        x0, y0 = abs(b.inner[0]), abs(b.inner[1])
        far = abs(b.outer[0]) - 4.0
        sb_x, sb_y = rng.uniform(*style.setback_m), rng.uniform(*style.setback_m)
        size = rng.uniform(*style.corner_size_m, size=2)
        to_street_x = np.array([-sx, 0.0])  # towards the north/south arm beside the block
        to_street_y = np.array([0.0, -sy])  # towards the east/west arm
        building(_rect(sx * (x0 + sb_x), sx * (x0 + sb_x + size[0]), sy * (y0 + sb_y), sy * (y0 + sb_y + size[1])),
                 [to_street_x, to_street_y])
        # a row along each street, starting past the corner building
        for along_axis in (1, 0):
            sb = sb_x if along_axis == 1 else sb_y
            across0 = (x0 if along_axis == 1 else y0) + sb
            s = (y0 if along_axis == 1 else x0) + sb + size[along_axis] + rng.uniform(*style.gap_m)
            while s < far - 8.0:
                frontage = min(rng.uniform(*style.frontage_m), far - s)
                depth = rng.uniform(*style.depth_m)
                if along_axis == 1:
                    ring = _rect(sx * across0, sx * (across0 + depth), sy * s, sy * (s + frontage))
                    building(ring, [to_street_x])
                else:
                    ring = _rect(sx * s, sx * (s + frontage), sy * across0, sy * (across0 + depth))
                    building(ring, [to_street_y])
                s += frontage + rng.uniform(*style.gap_m)
    return footprints


def add_trees(col: PartCollector, blocks: list[Block], style: BlockStyle, rng: np.random.Generator,
              footprints: list[np.ndarray]) -> None:
    """Street trees in the front gardens of every block, clear of buildings and of the junction."""
    trunks, canopies = [], []
    for b in blocks:
        x0, y0 = abs(b.inner[0]), abs(b.inner[1])
        far = abs(b.outer[0]) - 5.0
        for along_axis in (1, 0):
            s = (y0 if along_axis == 1 else x0) + rng.uniform(0, style.tree_spacing_m[1])
            while s < far:
                across = (x0 if along_axis == 1 else y0) + rng.uniform(1.2, 2.2)
                xy = np.array([across, s]) if along_axis == 1 else np.array([s, across])
                xy = xy * [b.sx, b.sy]
                s += rng.uniform(*style.tree_spacing_m)
                if np.linalg.norm(xy) < style.tree_free_radius_m:
                    continue
                r = rng.uniform(1.8, 3.0)
                if any(_near_rect(xy, fp, 0.5 * r) for fp in footprints):
                    continue
                trunk_h = rng.uniform(2.2, 3.2)
                v, f = cylinder_mesh(rng.uniform(0.12, 0.2), trunk_h + r * 0.6, sections=6)
                trunks.append((v + [xy[0], xy[1], 0.0], f))
                radii = np.array([r, r * rng.uniform(0.85, 1.1), r * rng.uniform(0.9, 1.3)])
                canopies.append((ellipsoid_mesh([xy[0], xy[1], trunk_h + radii[2] * 0.85], radii),
                                 int(rng.integers(len(FOLIAGE_SHADES)))))
    col.add("tree_trunks", mat.TRUNK, concat(trunks))
    for mesh, shade in canopies:
        colour = np.array(mat.FOLIAGE.color) * FOLIAGE_SHADES[shade]
        col.add("tree_canopies", mat.FOLIAGE.tinted(f"foliage_{shade}", colour), mesh)


def _near_rect(xy: np.ndarray, ring: np.ndarray, margin: float) -> bool:
    lo, hi = ring.min(0) - margin, ring.max(0) + margin
    return bool(np.all(xy >= lo) and np.all(xy <= hi))
