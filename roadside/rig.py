"""Poses of the roadside rig: where the LiDAR and each camera sit and look (from ``RigConfig``).

All matrices here are built from the config alone: the sensors are fixed on the pole, so the
calibration is the same for every frame (``kitti.calib.calib_from_rig`` writes it per frame
as KITTI expects).
"""

from __future__ import annotations

import math

import numpy as np

from roadside.config import CameraConfig, RigConfig
from roadside.geometry import LIDAR_TO_REFERENCE_ROTATION, rotation_z


def lidar_to_world(rig: RigConfig) -> np.ndarray:
    """``(4, 4)`` transform lidar frame -> world frame (metres): the LiDAR at ``height_m`` on the pole."""
    pose = np.eye(4)
    pose[:3, :3] = rotation_z(math.radians(rig.lidar_yaw_deg))
    pose[:3, 3] = (rig.pole_xy_m[0], rig.pole_xy_m[1], rig.height_m)
    return pose


def world_to_lidar(rig: RigConfig) -> np.ndarray:
    """``(4, 4)`` transform world frame -> lidar frame (inverse of :func:`lidar_to_world`)."""
    return np.linalg.inv(lidar_to_world(rig))


def lidar_to_camera_rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """``(3, 3)`` rotation lidar -> camera axes (x right, y down, z forward).

    The camera looks along ``yaw_deg`` (counter-clockwise from the LiDAR's +x), pitched down by
    ``pitch_deg`` (positive looks below the horizon).

    >>> lidar_to_camera_rotation(0.0, 0.0).astype(int).tolist()
    [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
    """
    yaw, pitch = math.radians(yaw_deg), math.radians(pitch_deg)
    forward = np.array([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(forward, right)
    return np.stack([right, down, forward])


def camera_intrinsics(camera: CameraConfig) -> np.ndarray:
    """``(3, 3)`` pinhole matrix ``[[f, 0, cx], [0, f, cy], [0, 0, 1]]`` in pixels (Eq. 5, square pixels)."""
    f = camera.f_px
    return np.array([[f, 0.0, camera.cx_px], [0.0, f, camera.cy_px], [0.0, 0.0, 1.0]])


def reference_to_camera(rig: RigConfig, k: int) -> np.ndarray:
    """``(3, 4)`` transform reference frame -> camera K frame ``[R_K | t_K]`` (metres).

    The cameras share the LiDAR's optical centre on the pole, so ``t_K = 0``.
    """
    if not 0 <= k < rig.num_cameras:
        raise IndexError(f"camera {k} does not exist: the rig has {rig.num_cameras} cameras")
    rot = lidar_to_camera_rotation(rig.camera_yaws_deg[k], rig.camera.pitch_deg) @ LIDAR_TO_REFERENCE_ROTATION.T
    return np.hstack([rot, np.zeros((3, 1))])


def camera_to_world(rig: RigConfig, k: int) -> np.ndarray:
    """``(4, 4)`` pose of camera K in the world (camera axes x right, y down, z forward -> world)."""
    lidar_to_cam = lidar_to_camera_rotation(rig.camera_yaws_deg[k], rig.camera.pitch_deg)
    cam_to_lidar = np.eye(4)
    cam_to_lidar[:3, :3] = lidar_to_cam.T
    return lidar_to_world(rig) @ cam_to_lidar
