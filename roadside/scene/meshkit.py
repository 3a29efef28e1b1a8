"""Small mesh-building kit for the world and the vehicles: polygons, prisms, boxes, ribbons.

Every function returns ``(vertices, faces)``: ``(V, 3)`` float64 metres and ``(F, 3)`` int64
vertex indices, wound counter-clockwise seen from outside (the face normal points out), so the
renderer can cull back faces. Flat faces get their own vertices (a box has 24, not 8), so a
vertex normal is its face's normal and baked lighting stays flat per face.

>>> v, f = box_mesh((0.0, 0.0, 1.0), (4.0, 2.0, 2.0), bottom=True)
>>> v.shape, f.shape, v.min(0).tolist(), v.max(0).tolist()
((24, 3), (12, 3), [-2.0, -1.0, 0.0], [2.0, 1.0, 2.0])
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import trimesh

from roadside.scene.materials import Material

MeshArrays = tuple[np.ndarray, np.ndarray]


# --------------------------------------------------------------------------- polygons


def signed_area(polygon: np.ndarray) -> float:
    """Signed area of a ``(N, 2)`` ring (positive when counter-clockwise), square metres.

    >>> signed_area(np.array([[0, 0], [2, 0], [2, 1], [0, 1]]))
    2.0
    """
    p = np.asarray(polygon, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def clean_ring(polygon: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """A ``(N, 2)`` ring without repeated, closing or collinear points, counter-clockwise.

    >>> clean_ring(np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 1], [0, 1], [0, 0]])).tolist()
    [[2.0, 0.0], [2.0, 1.0], [0.0, 1.0], [0.0, 0.0]]
    """
    p = np.asarray(polygon, dtype=np.float64)[:, :2]
    changed = True
    while changed and len(p) >= 3:
        changed = False
        keep = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1) > tol
        if not keep.all():
            p, changed = p[keep], True
            continue
        prev, nxt = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
        cross = (p[:, 0] - prev[:, 0]) * (nxt[:, 1] - p[:, 1]) - (p[:, 1] - prev[:, 1]) * (nxt[:, 0] - p[:, 0])
        seg = np.linalg.norm(p - prev, axis=1) * np.linalg.norm(nxt - p, axis=1)
        keep = np.abs(cross) > tol * np.maximum(seg, tol)
        # a spike (the ring turns back on itself) also has zero cross product: drop it too
        if not keep.all():
            p, changed = p[keep], True
    if len(p) >= 3 and signed_area(p) < 0:
        p = p[::-1]
    return p


def triangulate_polygon(polygon: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple ``(N, 2)`` counter-clockwise ring.

    Returns ``(N - 2, 3)`` indices into ``polygon``, each triangle counter-clockwise. Raises
    ValueError for a ring that is not simple (no ear can be clipped).

    >>> triangulate_polygon(np.array([[0, 0], [2, 0], [2, 2], [1, 1], [0, 2]])).shape
    (3, 3)
    """
    p = np.asarray(polygon, dtype=np.float64)
    if len(p) < 3:
        raise ValueError(f"a polygon needs 3 points, got {len(p)}")
    if signed_area(p) <= 0:
        raise ValueError("polygon must be counter-clockwise with positive area")
    idx = list(range(len(p)))
    tris: list[tuple[int, int, int]] = []

    def is_convex(a: int, b: int, c: int) -> bool:
        (ax, ay), (bx, by), (cx, cy) = p[a], p[b], p[c]
        return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) > 1e-12

    def inside(q: np.ndarray, a: int, b: int, c: int) -> bool:
        def side(u: np.ndarray, v: np.ndarray) -> float:
            return (v[0] - u[0]) * (q[1] - u[1]) - (v[1] - u[1]) * (q[0] - u[0])
        return side(p[a], p[b]) >= -1e-12 and side(p[b], p[c]) >= -1e-12 and side(p[c], p[a]) >= -1e-12

    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 10 * len(p) ** 2:
            raise ValueError("polygon is not simple: ear clipping found no ear")
        n = len(idx)
        for i in range(n):
            a, b, c = idx[(i - 1) % n], idx[i], idx[(i + 1) % n]
            if not is_convex(a, b, c):
                continue
            others = (j for j in idx if j not in (a, b, c))
            if any(inside(p[j], a, b, c) and not np.allclose(p[j], p[a]) and not np.allclose(p[j], p[c])
                   for j in others):
                continue
            tris.append((a, b, c))
            idx.pop(i)
            break
        else:
            raise ValueError("polygon is not simple: ear clipping found no ear")
    tris.append((idx[0], idx[1], idx[2]))
    return np.array(tris, dtype=np.int64)


def offset_polyline(polyline: np.ndarray, distance: float) -> np.ndarray:
    """Offset a ``(N, 2)`` polyline sideways by ``distance`` metres (positive = left of travel).

    Interior points use mitre joins (limited to 4x the distance at sharp turns).

    >>> offset_polyline(np.array([[0.0, 0.0], [10.0, 0.0]]), 1.5).tolist()
    [[0.0, 1.5], [10.0, 1.5]]
    """
    p = np.asarray(polyline, dtype=np.float64)[:, :2]
    seg = np.diff(p, axis=0)
    length = np.linalg.norm(seg, axis=1, keepdims=True)
    if np.any(length < 1e-9):
        raise ValueError("polyline has repeated points")
    t = seg / length
    n = np.stack([-t[:, 1], t[:, 0]], 1)
    normals = np.empty_like(p)
    normals[0], normals[-1] = n[0], n[-1]
    if len(p) > 2:
        m = n[:-1] + n[1:]
        m /= np.linalg.norm(m, axis=1, keepdims=True)
        cos = np.sum(m * n[1:], axis=1, keepdims=True)
        normals[1:-1] = m / np.maximum(cos, 0.25)
    return p + distance * normals


def polyline_length(polyline: np.ndarray) -> float:
    """Length in metres of a ``(N, 2|3)`` polyline."""
    return float(np.linalg.norm(np.diff(np.asarray(polyline, dtype=np.float64), axis=0), axis=1).sum())


def densify(polyline: np.ndarray, step_m: float) -> np.ndarray:
    """The ``(N, D)`` polyline with points added so no segment is longer than ``step_m``.

    >>> densify(np.array([[0.0, 0.0], [10.0, 0.0]]), 4.0)[:, 0].round(3).tolist()
    [0.0, 3.333, 6.667, 10.0]
    """
    p = np.asarray(polyline, dtype=np.float64)
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step_m)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


def sub_polyline(polyline: np.ndarray, start: float, end: float) -> np.ndarray:
    """The piece of a ``(N, 2)`` polyline between arc lengths ``start`` and ``end`` (metres).

    >>> sub_polyline(np.array([[0.0, 0.0], [10.0, 0.0]]), 2.0, 5.0).tolist()
    [[2.0, 0.0], [5.0, 0.0]]
    """
    p = np.asarray(polyline, dtype=np.float64)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    start, end = max(0.0, start), min(float(s[-1]), end)
    inner = p[(s > start) & (s < end)]
    a = np.array([np.interp(start, s, p[:, k]) for k in range(p.shape[1])])
    b = np.array([np.interp(end, s, p[:, k]) for k in range(p.shape[1])])
    return np.vstack([a, inner, b])


# --------------------------------------------------------------------------- meshes


def quads_to_faces(n_quads: int, start: int = 0) -> np.ndarray:
    """Faces of ``n_quads`` quads stored as 4 consecutive vertices each (counter-clockwise)."""
    base = start + 4 * np.arange(n_quads)[:, None]
    return np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=0)


def polygon_mesh(polygon: np.ndarray, z: float) -> MeshArrays:
    """A flat, upward-facing ``(N, 2)`` polygon at height ``z`` (metres)."""
    ring = clean_ring(polygon)
    faces = triangulate_polygon(ring)
    return np.column_stack([ring, np.full(len(ring), float(z))]), faces


def star_polygon_mesh(polygon: np.ndarray, z: float, step_m: float) -> MeshArrays:
    """A flat upward polygon tessellated into cells of about ``step_m`` (for smooth vertex tints).

    The polygon must be star-shaped around its vertex centroid (a junction is); otherwise this
    falls back to :func:`polygon_mesh` (no interior vertices).
    """
    ring = clean_ring(polygon)
    c = ring.mean(0)
    a, b = ring, np.roll(ring, -1, axis=0)
    cross = (a[:, 0] - c[0]) * (b[:, 1] - c[1]) - (a[:, 1] - c[1]) * (b[:, 0] - c[0])
    if np.any(cross <= 0):
        return polygon_mesh(polygon, z)
    n = max(1, int(np.ceil(np.linalg.norm(ring - c, axis=1).max() / step_m)))
    # each fan triangle (c, a, b) subdivided n times: rows k = 0..n hold k + 1 points, so the
    # spokes c -> a of neighbouring fans carry the same points and the pieces meet without cracks
    k = np.concatenate([np.full(r + 1, r) for r in range(n + 1)])
    j = np.concatenate([np.arange(r + 1) for r in range(n + 1)])
    # point (k, j) has index i = k (k + 1) / 2 + j, so (k + 1, j) is i + k + 1
    up = [(i, i + k[i] + 1, i + k[i] + 2) for i in range(len(k)) if k[i] < n]
    down = [(i, i + k[i] + 2, i + 1) for i in range(len(k)) if k[i] < n and j[i] < k[i]]
    faces = np.array(up + down, dtype=np.int64)
    u = (k / n)[:, None]
    w = np.divide(j, k, out=np.zeros(len(k)), where=k > 0)[:, None]
    parts = []
    for ai, bi in zip(a, b):
        pts = c + u * ((1 - w) * (ai - c) + w * (bi - c))
        parts.append((np.column_stack([pts, np.full(len(pts), float(z))]), faces))
    return concat(parts)


def prism_mesh(polygon: np.ndarray, z0: float, z1: float, top: bool = True, sides: bool = True) -> MeshArrays:
    """The vertical extrusion of a ``(N, 2)`` polygon from ``z0`` to ``z1``: top cap and side walls.

    The bottom cap is left out (it lies on the ground and is never seen).
    """
    ring = clean_ring(polygon)
    parts: list[MeshArrays] = []
    if top:
        parts.append((np.column_stack([ring, np.full(len(ring), float(z1))]), triangulate_polygon(ring)))
    if sides:
        a, b = ring, np.roll(ring, -1, axis=0)
        quads = np.stack([np.column_stack([a, np.full(len(a), z0)]), np.column_stack([b, np.full(len(a), z0)]),
                          np.column_stack([b, np.full(len(a), z1)]), np.column_stack([a, np.full(len(a), z1)])], 1)
        parts.append((quads.reshape(-1, 3), quads_to_faces(len(a))))
    return concat(parts)


def box_mesh(centre: tuple[float, float, float] | np.ndarray, size: tuple[float, float, float] | np.ndarray,
             yaw: float = 0.0, bottom: bool = False) -> MeshArrays:
    """An oriented box: ``centre`` (3,) and ``size`` (l, w, h) metres, ``yaw`` radians about +z.

    The bottom face is left out unless ``bottom`` (boxes standing on the ground never show it).
    """
    l, w, h = (float(s) / 2 for s in size)
    c = np.array([[-l, -w, -h], [l, -w, -h], [l, w, -h], [-l, w, -h], [-l, -w, h], [l, -w, h], [l, w, h], [-l, w, h]])
    faces = [(4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    if bottom:
        faces.append((3, 2, 1, 0))
    verts = c[np.array(faces).ravel()]
    cy, sy = np.cos(yaw), np.sin(yaw)
    rot = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return verts @ rot.T + np.asarray(centre, dtype=np.float64), quads_to_faces(len(faces))


def quad_mesh(corners: np.ndarray) -> MeshArrays:
    """One quad from ``(4, 3)`` corners in counter-clockwise order seen from its front."""
    return np.asarray(corners, dtype=np.float64).reshape(4, 3), quads_to_faces(1)


def ribbon_mesh(polyline: np.ndarray, width: float, z: float, offset: float = 0.0) -> MeshArrays:
    """An upward-facing band of ``width`` metres along a ``(N, 2)`` polyline at height ``z``.

    ``offset`` shifts the band's centre line sideways (positive = left of travel).
    """
    left = offset_polyline(polyline, offset + width / 2)
    right = offset_polyline(polyline, offset - width / 2)
    n = len(left) - 1
    quads = np.stack([right[:-1], right[1:], left[1:], left[:-1]], 1)  # counter-clockwise from above
    verts = np.concatenate([quads.reshape(-1, 2), np.full((4 * n, 1), float(z))], axis=1)
    return verts, quads_to_faces(n)


def dashed_ribbon_mesh(polyline: np.ndarray, width: float, z: float, dash: float, gap: float,
                       offset: float = 0.0, phase: float = 0.0) -> MeshArrays:
    """Dashes of ``dash`` metres every ``dash + gap`` metres along a polyline (see :func:`ribbon_mesh`)."""
    total = polyline_length(polyline)
    parts = []
    s = phase
    while s < total - 0.2:
        piece = sub_polyline(polyline, s, min(s + dash, total))
        if polyline_length(piece) > 0.2:
            parts.append(ribbon_mesh(piece, width, z, offset))
        s += dash + gap
    return concat(parts)


def grid_mesh(x0: float, x1: float, y0: float, y1: float, z: float, cell_m: float) -> MeshArrays:
    """An upward-facing rectangle ``[x0, x1] x [y0, y1]`` at height ``z``, split into ~``cell_m`` cells
    with shared vertices (so per-vertex tints vary smoothly)."""
    nx = max(1, int(round(abs(x1 - x0) / cell_m)))
    ny = max(1, int(round(abs(y1 - y0) / cell_m)))
    xs, ys = np.linspace(min(x0, x1), max(x0, x1), nx + 1), np.linspace(min(y0, y1), max(y0, y1), ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    verts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, float(z))])
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    a = (i * (ny + 1) + j).ravel()
    b, c, d = a + (ny + 1), a + (ny + 1) + 1, a + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return verts, faces


def smooth_noise(xy: np.ndarray, rng_seed: int, scale_m: float, amplitude: float, octaves: int = 4) -> np.ndarray:
    """``(N,)`` smooth pseudo-random field ``1 + amplitude * noise(xy / scale_m)``, noise in [-1, 1].

    A sum of randomly oriented sinusoids (seeded): continuous, so tinted meshes show no seams.

    >>> t = smooth_noise(np.array([[0.0, 0.0], [0.1, 0.0], [50.0, 20.0]]), 0, 10.0, 0.05)
    >>> bool(abs(t[0] - t[1]) < 0.01 and np.all(np.abs(t - 1) <= 0.05))
    True
    """
    rng = np.random.default_rng(rng_seed)
    p = np.asarray(xy, dtype=np.float64)[:, :2] / scale_m
    total = np.zeros(len(p))
    weight = 0.0
    for k in range(octaves):
        for _ in range(3):
            ang = rng.uniform(0, 2 * np.pi)
            freq = 2.0 ** k * rng.uniform(0.7, 1.3)
            total += np.sin(freq * (p[:, 0] * np.cos(ang) + p[:, 1] * np.sin(ang)) + rng.uniform(0, 2 * np.pi)) / 2.0 ** k
            weight += 1.0 / 2.0 ** k
    return 1.0 + amplitude * total / weight


def cylinder_mesh(radius: float, height: float, sections: int = 8) -> MeshArrays:
    """A closed cylinder along +z from ``z = 0`` to ``height``, centred on the z axis."""
    cyl = trimesh.creation.cylinder(radius=radius, height=height, sections=sections)
    return np.asarray(cyl.vertices) + [0.0, 0.0, height / 2], np.asarray(cyl.faces, dtype=np.int64)


def ellipsoid_mesh(centre: np.ndarray, radii: np.ndarray, subdivisions: int = 1) -> MeshArrays:
    """An ellipsoid (a scaled icosphere: 80 faces at ``subdivisions=1``)."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.asarray(sphere.vertices) * np.asarray(radii) + np.asarray(centre), np.asarray(sphere.faces, dtype=np.int64)


def transform_mesh(mesh: MeshArrays, matrix: np.ndarray) -> MeshArrays:
    """Apply a ``(4, 4)`` rigid transform to a mesh's vertices."""
    v, f = mesh
    return v @ matrix[:3, :3].T + matrix[:3, 3], f


def concat(meshes: list[MeshArrays]) -> MeshArrays:
    """Concatenate meshes into one ``(vertices, faces)`` pair."""
    meshes = [m for m in meshes if len(m[1])]
    if not meshes:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    offsets = np.cumsum([0] + [len(v) for v, _ in meshes[:-1]])
    return (np.concatenate([v for v, _ in meshes]),
            np.concatenate([f + o for (_, f), o in zip(meshes, offsets)]).astype(np.int64))


# --------------------------------------------------------------------------- parts


@dataclass(frozen=True)
class Part:
    """One named piece of the static world in one material.

    Attributes:
        name: what it is (``"road"``, ``"lane_marking"``, ``"building_03"``, ...).
        mesh: the triangles, world frame (x east, y north, z up, metres).
        material: render colour and LiDAR reflectivity of every triangle.
        tint: optional ``(V,)`` per-vertex brightness factor on the material colour (worn asphalt,
            patchy grass); ``None`` is 1 everywhere.
    """

    name: str
    mesh: trimesh.Trimesh
    material: Material
    tint: np.ndarray | None = None


class PartCollector:
    """Accumulate triangles per (part name, material) and hand them out as :class:`Part` objects."""

    def __init__(self) -> None:
        self._groups: dict[tuple[str, str], list[MeshArrays]] = defaultdict(list)
        self._tints: dict[tuple[str, str], list[np.ndarray | None]] = defaultdict(list)
        self._materials: dict[tuple[str, str], Material] = {}

    def add(self, name: str, material: Material, mesh: MeshArrays, tint: np.ndarray | None = None) -> None:
        if len(mesh[1]) == 0:
            return
        key = (name, material.name)
        prev = self._materials.setdefault(key, material)
        if prev != material:
            raise ValueError(f"part {name!r}: two different materials named {material.name!r}")
        self._groups[key].append(mesh)
        self._tints[key].append(tint)

    def parts(self) -> list[Part]:
        out = []
        for key, meshes in self._groups.items():
            v, f = concat(meshes)
            tints = self._tints[key]
            tint = None
            if any(t is not None for t in tints):
                tint = np.concatenate([np.ones(len(m[0])) if t is None else t for m, t in zip(meshes, tints)])
            out.append(Part(key[0], trimesh.Trimesh(v, f, process=False), self._materials[key], tint))
        return out
