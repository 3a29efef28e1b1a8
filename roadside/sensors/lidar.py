"""The rig's 64-channel LiDAR: open3d ray casting against the same triangles the cameras render.

Model (Table 2, CARLA's ray-cast LiDAR):

* **rays**: ``channels`` beams at elevations spread evenly from ``upper_fov_deg`` (+5) down to
  ``lower_fov_deg`` (-35), each fired at ``azimuth_steps`` evenly spaced azimuths per sweep
  (64 x 390 = 24,960 rays, the 25,000 of 500,000 points/s at 20 Hz);
* **range**: returns beyond ``range_m`` (100 m) are lost;
* **intensity**: ``reflectivity(material) * exp(-attenuation_per_m * range)``;
* **noise**: Gaussian range noise along the ray, ``noise_stddev_m`` (0.01 m);
* **drop-off**: ``dropoff_rate`` (20 %) of the returns are removed at random, except returns with
  intensity above ``dropoff_intensity_limit`` (0.8).

The static world never moves and the rays are fixed, so the static world is ray cast **once**, when
the LiDAR is built; every sweep casts only against a small scene of that frame's vehicles and keeps
the nearer hit per ray. Randomness comes only from the ``rng`` passed to :meth:`Lidar.scan`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from roadside.config import LidarConfig, RigConfig
from roadside.rig import lidar_to_world
from roadside.scene.vehicles import PosedVehicles, pose_vehicles
from roadside.scene.world import World
from roadside.sim.state import VehicleStates


def ray_elevations_deg(config: LidarConfig) -> np.ndarray:
    """``(channels,)`` beam elevations, degrees, from the highest to the lowest.

    >>> ray_elevations_deg(LidarConfig())[[0, -1]].tolist()
    [5.0, -35.0]
    """
    return np.linspace(config.upper_fov_deg, config.lower_fov_deg, config.channels)


def ray_directions(config: LidarConfig) -> np.ndarray:
    """``(channels * azimuth_steps, 3)`` float32 unit ray directions in the LiDAR frame.

    Channel-major: ray ``c * azimuth_steps + a`` is channel ``c`` at azimuth ``a * 360 / steps``
    degrees, counter-clockwise from the LiDAR's +x.

    >>> d = ray_directions(LidarConfig())
    >>> d.shape, bool(np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6))
    ((24960, 3), True)
    """
    el = np.radians(ray_elevations_deg(config))[:, None]
    az = np.radians(np.arange(config.azimuth_steps) * (360.0 / config.azimuth_steps))[None, :]
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el) * np.ones_like(az)], -1)
    return d.reshape(-1, 3).astype(np.float32)


@dataclass(frozen=True)
class RayHits:
    """The noise-free returns of one sweep (rays that hit something within range).

    Attributes:
        ray_index: ``(M,)`` int32 index into :func:`ray_directions`.
        range_m: ``(M,)`` float32 distance from the LiDAR, metres.
        reflectivity: ``(M,)`` float32 of the surface hit, in [0, 1].
        instance: ``(M,)`` int32 vehicle index (row of the frame's ``VehicleStates``) or -1 (world).
    """

    ray_index: np.ndarray
    range_m: np.ndarray
    reflectivity: np.ndarray
    instance: np.ndarray

    def __len__(self) -> int:
        return int(self.ray_index.shape[0])


def _scene(vertices: np.ndarray, faces: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32)),
                        o3d.core.Tensor(np.ascontiguousarray(faces, dtype=np.uint32)))
    return scene


class Lidar:
    """Ray-cast LiDAR of the rig over a static world; ``scan(vehicles, rng) -> (points, instance)``."""

    def __init__(self, world: World, rig: RigConfig) -> None:
        self.config = rig.lidar
        pose = lidar_to_world(rig)
        self.directions = ray_directions(self.config)  # lidar frame
        dirs_world = (self.directions.astype(np.float64) @ pose[:3, :3].T).astype(np.float32)
        origin = np.broadcast_to(pose[:3, 3].astype(np.float32), dirs_world.shape)
        self._rays = o3d.core.Tensor(np.ascontiguousarray(np.concatenate([origin, dirs_world], 1)))
        arrays = world.arrays()
        result = _scene(arrays.vertices, arrays.faces).cast_rays(self._rays)
        t = result["t_hit"].numpy()
        hit = np.isfinite(t) & (t <= self.config.range_m)
        self._static_t = np.where(hit, t, np.inf).astype(np.float32)
        prim = result["primitive_ids"].numpy()
        self._static_refl = np.where(hit, arrays.face_reflectivity[np.where(hit, prim, 0)], 0.0).astype(np.float32)

    @property
    def num_rays(self) -> int:
        return int(self.directions.shape[0])

    def cast(self, vehicles: VehicleStates | PosedVehicles) -> RayHits:
        """Noise-free returns of one sweep: the nearer of the static world's and the vehicles' hits."""
        posed = vehicles if isinstance(vehicles, PosedVehicles) else pose_vehicles(vehicles)
        t = self._static_t
        refl = self._static_refl
        instance = np.full(self.num_rays, -1, dtype=np.int32)
        if len(posed):
            result = _scene(posed.vertices, posed.faces).cast_rays(self._rays)
            tv = result["t_hit"].numpy()
            nearer = np.isfinite(tv) & (tv < t) & (tv <= self.config.range_m)
            if nearer.any():
                prim = result["primitive_ids"].numpy()[nearer]
                t = np.where(nearer, tv, t)
                refl = refl.copy()
                refl[nearer] = posed.face_reflectivity[prim]
                instance[nearer] = posed.face_instance[prim]
        idx = np.flatnonzero(np.isfinite(t)).astype(np.int32)
        return RayHits(idx, t[idx].astype(np.float32), refl[idx], instance[idx])

    def measure(self, hits: RayHits, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply intensity, range noise and drop-off to noise-free ``hits``.

        Returns:
            ``points`` ``(N, 4)`` float32 ``x y z intensity`` in the LiDAR frame, ``instance`` ``(N,)``
            int32 and ``kept`` ``(N,)`` int64 indices into ``hits`` of the returned points.
        """
        cfg = self.config
        intensity = (hits.reflectivity * np.exp(-cfg.attenuation_per_m * hits.range_m)).astype(np.float32)
        noise = rng.normal(0.0, cfg.noise_stddev_m, size=len(hits)).astype(np.float32)
        drop = rng.random(len(hits)) < cfg.dropoff_rate
        keep = ~drop | (intensity > cfg.dropoff_intensity_limit)
        kept = np.flatnonzero(keep)
        r = hits.range_m[kept] + noise[kept]
        xyz = self.directions[hits.ray_index[kept]] * r[:, None]
        points = np.concatenate([xyz, intensity[kept, None]], 1).astype(np.float32)
        return points, hits.instance[kept].copy(), kept

    def scan(self, vehicles: VehicleStates | PosedVehicles, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """One sweep.

        Args:
            vehicles: the frame's vehicles (or already posed meshes).
            rng: the only source of randomness (noise, drop-off); the same state gives the same sweep.

        Returns:
            ``points`` ``(N, 4)`` float32 ``x y z intensity`` in the LiDAR frame (metres; intensity in
            [0, 1]) and ``instance`` ``(N,)`` int32: the index into ``vehicles`` of the vehicle a point
            lies on, or -1 for the static world.
        """
        points, instance, _ = self.measure(self.cast(vehicles), rng)
        return points, instance
