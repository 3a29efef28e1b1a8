"""Analytic LiDAR sweeps of boxes on a flat road: for tests and benchmarks before (or beside) the simulation.

Not the simulator (``roadside.sensors`` ray-casts the meshed scene); this casts the rig's beam
pattern against the road plane and cuboids, so a point cloud with the roadside LiDAR's ring
structure, range limit, occlusion and sparsity can be made in milliseconds, with exact boxes.
Frame: lidar (origin at the LiDAR, z up); the road is ``z = -height_m``.
"""

from __future__ import annotations

import math

import numpy as np

from roadside.config import LidarConfig

#: Typical ``l, w, h`` (metres) of the simulation's vehicle types, and their spread.
TYPE_SIZES = {"Car": (4.5, 1.85, 1.5), "Van": (5.2, 2.0, 2.1), "Truck": (8.0, 2.5, 3.4), "Bus": (12.0, 2.55, 3.2)}


def random_vehicle_boxes(
    rng: np.random.Generator,
    count: int,
    height_m: float = 3.17,
    max_distance_m: float = 48.0,
    lane_width_m: float = 3.5,
    mix: tuple[float, float, float, float] = (0.7, 0.15, 0.08, 0.07),
) -> tuple[np.ndarray, np.ndarray]:
    """Vehicles on the lanes of a 4-arm intersection centred on the pole, not overlapping.

    Returns ``(M, 7)`` boxes ``(x, y, z, l, w, h, yaw)`` (lidar frame, on the road ``z = -height_m``)
    and ``(M,)`` KITTI types; ``M <= count`` (placements that would overlap are dropped).
    """
    types = np.array(list(TYPE_SIZES))
    boxes, kinds = [], []
    for _ in range(count * 4):
        if len(boxes) == count:
            break
        t = types[rng.choice(4, p=np.asarray(mix) / sum(mix))]
        l, w, h = np.asarray(TYPE_SIZES[t]) * rng.uniform(0.92, 1.08, 3)
        arm = rng.integers(4)
        lane = rng.choice([-1.5, -0.5, 0.5, 1.5]) * lane_width_m
        along = rng.uniform(4.0, max_distance_m)
        heading = arm * math.pi / 2 + (0.0 if lane > 0 else math.pi)
        c, s = math.cos(arm * math.pi / 2), math.sin(arm * math.pi / 2)
        x, y = along * c - lane * s, along * s + lane * c
        yaw = (heading + rng.normal(0, 0.03) + math.pi) % (2 * math.pi) - math.pi
        box = np.array([x, y, -height_m + h / 2, l, w, h, yaw])
        if any(np.hypot(*(b[:2] - box[:2])) < (b[3] + box[3]) / 2 + 0.5 for b in boxes):
            continue
        boxes.append(box)
        kinds.append(str(t))
    return np.asarray(boxes, dtype=np.float64).reshape(-1, 7), np.asarray(kinds, dtype="<U16")


def beam_directions(lidar: LidarConfig) -> np.ndarray:
    """``(channels * azimuth_steps, 3)`` unit ray directions of one sweep, lidar frame."""
    el = np.radians(np.linspace(lidar.upper_fov_deg, lidar.lower_fov_deg, lidar.channels))
    az = np.linspace(-math.pi, math.pi, lidar.azimuth_steps, endpoint=False)
    el, az = np.meshgrid(el, az, indexing="ij")
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)


def raycast_sweep(
    boxes: np.ndarray,
    rng: np.random.Generator,
    height_m: float = 3.17,
    lidar: LidarConfig | None = None,
    obstacles: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Cast one sweep against the road plane, ``boxes`` and unlabelled ``obstacles`` (e.g. buildings).

    Args:
        boxes: ``(M, 7)`` labelled cuboids, lidar frame.
        rng: for range noise (``lidar.noise_stddev_m``), drop-off and intensities.
        height_m: LiDAR height above the road.
        lidar: beam pattern (default: Table 2, 64 x 390 rays, 100 m).
        obstacles: ``(K, 7)`` more cuboids that occlude and return points but are not labelled.

    Returns:
        ``(N, 4)`` float32 ``x y z intensity`` points and ``(M,)`` int returns on each box.
    """
    lidar = lidar or LidarConfig()
    d = beam_directions(lidar)
    solids = np.concatenate([np.asarray(boxes, np.float64).reshape(-1, 7),
                             np.zeros((0, 7)) if obstacles is None else np.asarray(obstacles, np.float64)])
    t_best = np.full(d.shape[0], np.inf)
    hit = np.full(d.shape[0], -1)
    down = d[:, 2] < -1e-9
    t_best[down] = -height_m / d[down, 2]
    for k, (x, y, z, l, w, h, yaw) in enumerate(solids):
        c, s = math.cos(yaw), math.sin(yaw)
        o = np.array([-x * c - y * s, x * s - y * c, -z])  # lidar origin in the box frame
        dl = np.stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c, d[:, 2]], -1)
        half = np.array([l, w, h]) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-half - o) / dl, (half - o) / dl
        t_near = np.nanmax(np.minimum(t1, t2), axis=1)
        t_far = np.nanmin(np.maximum(t1, t2), axis=1)
        ok = (t_far >= t_near) & (t_near > 0) & (t_near < t_best)
        t_best[ok] = t_near[ok]
        hit[ok] = k
    t = t_best + rng.normal(0.0, lidar.noise_stddev_m, t_best.shape)
    keep = np.isfinite(t_best) & (t_best <= lidar.range_m)
    material = np.where(hit >= 0, 0.6, 0.25) * rng.uniform(0.7, 1.0, t.shape)
    intensity = material * np.exp(-lidar.attenuation_per_m * t)
    drop = (rng.random(t.shape) < lidar.dropoff_rate) & (intensity <= lidar.dropoff_intensity_limit)
    keep &= ~drop
    pts = np.concatenate([d[keep] * t[keep, None], intensity[keep, None]], 1).astype(np.float32)
    n_boxes = np.asarray(boxes).reshape(-1, 7).shape[0]
    returns = np.bincount(hit[keep][hit[keep] >= 0], minlength=solids.shape[0])[:n_boxes]
    return pts, returns


def corner_buildings(height_m: float = 3.17, offset_m: float = 26.0, size_m: float = 24.0) -> np.ndarray:
    """``(4, 7)`` building blocks at the four corners of the intersection (unlabelled obstacles)."""
    c = offset_m + size_m / 2
    return np.array([[sx * c, sy * c, -height_m + 6.0, size_m, size_m, 12.0, 0.0]
                     for sx in (-1, 1) for sy in (-1, 1)])
