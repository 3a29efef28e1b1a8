"""The classical roadside LiDAR detector (Table 4's non-learned row): ground removal, clustering, box fitting.

What a fixed roadside sensor allows without training: the road plane is fitted once per sweep
near the known mounting height and its points removed; what stands on it is clustered in a
bird's-eye occupancy grid (connected cells); each cluster gets an oriented box by the search-based
rectangle fit of Zhang et al. (2017, "closeness" criterion), completed to a minimum vehicle size
away from the sensor (a vehicle shows the LiDAR at most two sides), and kept if its size is that
of a vehicle. Boxes are ``(x, y, z, l, w, h, yaw)``, lidar frame.

Limits, by construction: clusters that reach above ``max_height_m`` (facades, trees) are dropped
whole, so a vehicle touching one is lost; a vehicle seen head-on shows a front face and flat scan
lines on its roof, which are not clustered with it, so its length is the completion length (a bus
seen head-on becomes a car-sized box); vehicles closer than ``cell_m`` merge.

>>> from roadside.detect3d.pointpillars.synthetic import raycast_sweep
>>> box = np.array([[15.0, 4.0, -2.42, 4.5, 1.8, 1.5, 0.3]])
>>> pts, _ = raycast_sweep(box, np.random.default_rng(0))
>>> det = detect(pts, Baseline3dConfig())
>>> len(det), det.types.tolist(), det.boxes[0, :2].round(0).tolist()
(1, ['Car'], [15.0, 4.0])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from roadside.detections.boxes3d import Detections3D


@dataclass(frozen=True)
class Baseline3dConfig:
    """Parameters of the classical detector (metres unless stated).

    Attributes:
        road_z: expected road height in the lidar frame (``-rig.height_m``).
        ground_search_m: points within this of ``road_z`` seed the road-plane fit.
        ground_tolerance_m: points closer than this to the fitted plane are road.
        max_height_m: a cluster reaching higher than this above the road is not a vehicle (a facade,
            a tree, a pole): it is dropped whole, not cut, so its lower part leaves no fragments.
        half_extent_m: the square ``|x|, |y| <= half_extent_m`` is searched (the 100 m x 100 m area).
        cell_m: bird's-eye grid cell for clustering; 8-connected cells form one object.
        min_points: smallest cluster kept.
        min_size_lw, max_size_lw: ``(l, w)`` bounds of a vehicle after completion.
        min_height_m: a vehicle's highest point is at least this above the road.
        min_vertical_extent_m: a cluster must span this much height: flat fragments (a roof's scan
            lines near the pole, road paint, kerbs) are not objects on their own.
        complete_to_lw: ``(l, w)`` a partly seen box is grown to, away from the sensor.
        angle_step_deg: resolution of the rectangle fit.
    """

    road_z: float = -3.17
    ground_search_m: float = 0.4
    ground_tolerance_m: float = 0.2
    max_height_m: float = 4.6
    half_extent_m: float = 51.2
    cell_m: float = 0.6
    min_points: int = 6
    min_size_lw: tuple[float, float] = (1.5, 0.8)
    max_size_lw: tuple[float, float] = (16.0, 3.6)
    min_height_m: float = 0.9
    min_vertical_extent_m: float = 0.3
    complete_to_lw: tuple[float, float] = (4.2, 1.7)
    angle_step_deg: float = 1.0


def fit_road_plane(points: np.ndarray, road_z: float, search_m: float, iterations: int = 3) -> np.ndarray:
    """Least-squares plane ``z = a x + b y + c`` through the points near ``road_z``, refitted on its inliers.

    Args:
        points: ``(N, >=3)`` lidar frame.

    Returns:
        ``(3,)`` ``(a, b, c)``; the flat plane ``(0, 0, road_z)`` when too few points are near the road.
    """
    p = np.asarray(points, dtype=np.float64)
    cand = p[np.abs(p[:, 2] - road_z) < search_m, :3]
    coef = np.array([0.0, 0.0, road_z])
    for _ in range(iterations):
        if cand.shape[0] < 20:
            return coef
        a = np.column_stack([cand[:, 0], cand[:, 1], np.ones(len(cand))])
        coef = np.linalg.lstsq(a, cand[:, 2], rcond=None)[0]
        res = np.abs(a @ coef - cand[:, 2])
        cand = cand[res < max(0.05, 2.5 * np.median(res))]
    return coef


def fit_rectangle(xy: np.ndarray, angle_step_deg: float = 1.0) -> tuple[np.ndarray, float, float, float]:
    """Oriented rectangle of a cluster by the closeness criterion (Zhang et al. 2017).

    Args:
        xy: ``(n, 2)`` points, metres.

    Returns:
        ``centre`` ``(2,)``, ``length`` (the longer side), ``width``, ``yaw`` (along the length, radians).
    """
    angles = np.radians(np.arange(0.0, 90.0, angle_step_deg))
    e1 = np.stack([np.cos(angles), np.sin(angles)], -1)  # (A, 2)
    e2 = np.stack([-np.sin(angles), np.cos(angles)], -1)
    c1, c2 = e1 @ xy.T, e2 @ xy.T  # (A, n)
    d1 = np.minimum(c1.max(1, keepdims=True) - c1, c1 - c1.min(1, keepdims=True))
    d2 = np.minimum(c2.max(1, keepdims=True) - c2, c2 - c2.min(1, keepdims=True))
    closeness = (1.0 / np.maximum(np.minimum(d1, d2), 0.01)).sum(1)
    k = int(np.argmax(closeness))
    lo1, hi1, lo2, hi2 = c1[k].min(), c1[k].max(), c2[k].min(), c2[k].max()
    centre = e1[k] * (lo1 + hi1) / 2 + e2[k] * (lo2 + hi2) / 2
    a, b, yaw = hi1 - lo1, hi2 - lo2, float(angles[k])
    if b > a:
        a, b, yaw = b, a, yaw + math.pi / 2
    return centre, float(a), float(b), yaw


def _complete(centre: np.ndarray, length: float, width: float, yaw: float, lw: tuple[float, float]):
    """Grow a box seen from the origin to at least ``lw``, moving its centre away from the sensor.

    A single short face (no longer than a wide vehicle is wide) that faces the sensor is a front or
    rear: the vehicle's length then runs along the line of sight, behind that face.
    """
    u = np.array([math.cos(yaw), math.sin(yaw)])
    ray = centre / max(float(np.linalg.norm(centre)), 1e-6)
    if length < lw[1] + 0.9 and width < 0.6 * lw[1] and abs(float(u @ ray)) < 0.5:
        length, width, yaw = width, length, yaw + math.pi / 2
        u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-math.sin(yaw), math.cos(yaw)])
    out = centre.copy()
    for axis, size, target in ((u, length, lw[0]), (v, width, lw[1])):
        grow = max(0.0, target - size)
        away = 1.0 if float(axis @ centre) >= 0 else -1.0
        out = out + axis * away * grow / 2
    return out, max(length, lw[0]), max(width, lw[1]), yaw


def _vehicle_type(length: float, height: float) -> str:
    if length > 10.0:
        return "Bus"
    if length > 6.5:
        return "Truck"
    return "Van" if height > 1.9 else "Car"


def detect(points: np.ndarray, config: Baseline3dConfig) -> Detections3D:
    """Vehicles in one ``(N, >=3)`` sweep (lidar frame) by ground removal, clustering and box fitting.

    Scores grow with the points on the object (``1 - exp(-n / 40)``): the better seen, the surer.
    """
    cfg = config
    p = np.asarray(points, dtype=np.float64)[:, :3]
    a, b, c = fit_road_plane(p, cfg.road_z, cfg.ground_search_m)
    height = p[:, 2] - (a * p[:, 0] + b * p[:, 1] + c)
    keep = ((height > cfg.ground_tolerance_m)
            & (np.abs(p[:, 0]) < cfg.half_extent_m) & (np.abs(p[:, 1]) < cfg.half_extent_m))
    p, height = p[keep], height[keep]
    if p.shape[0] == 0:
        return Detections3D.empty()
    n_cells = int(math.ceil(2 * cfg.half_extent_m / cfg.cell_m))
    ij = np.clip(((p[:, :2] + cfg.half_extent_m) / cfg.cell_m).astype(np.int64), 0, n_cells - 1)
    occupied = np.zeros((n_cells, n_cells), dtype=bool)
    occupied[ij[:, 0], ij[:, 1]] = True
    labels, count = ndimage.label(occupied, structure=np.ones((3, 3), dtype=bool))
    cluster = labels[ij[:, 0], ij[:, 1]] - 1
    order = np.argsort(cluster, kind="stable")
    bounds = np.searchsorted(cluster[order], np.arange(count + 1))
    boxes, scores, types = [], [], []
    for k in range(count):
        members = order[bounds[k]:bounds[k + 1]]
        if members.size < cfg.min_points:
            continue
        xy, h = p[members, :2], float(height[members].max())
        if h > cfg.max_height_m or h - float(height[members].min()) < cfg.min_vertical_extent_m:
            continue
        centre, length, width, yaw = fit_rectangle(xy, cfg.angle_step_deg)
        if length > cfg.max_size_lw[0] or width > cfg.max_size_lw[1] or h < cfg.min_height_m:
            continue
        centre, length, width, yaw = _complete(centre, length, width, yaw, cfg.complete_to_lw)
        if length < cfg.min_size_lw[0] or width < cfg.min_size_lw[1]:
            continue
        ground = a * centre[0] + b * centre[1] + c
        yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
        boxes.append([centre[0], centre[1], ground + h / 2, length, width, h, yaw])
        scores.append(1.0 - math.exp(-members.size / 40.0))
        types.append(_vehicle_type(length, h))
    if not boxes:
        return Detections3D.empty()
    order = np.argsort(-np.asarray(scores), kind="stable")
    return Detections3D(boxes=np.asarray(boxes)[order], scores=np.asarray(scores)[order],
                        types=np.asarray(types, dtype="<U16")[order])
