"""Hand-made scenes for the fusion tests: vehicles on the arms, their exact 2D boxes in each image."""

from __future__ import annotations

import numpy as np

from roadside.config import RigConfig
from roadside.detections.frames import CameraDetections, LidarDetections
from roadside.fusion.lift import road_yaw_prior
from roadside.fusion.sensors import SensorGeometry
from roadside.geometry import box_corners, boxes_to_image_2d, transform_points
from roadside.kitti.calib import calib_from_rig

RIG = RigConfig()
CALIB = calib_from_rig(RIG)
GEOM = SensorGeometry.of(CALIB, RIG)
CAR = (4.35, 1.8, 1.55)


def box_on_arm(k: int, distance: float, lateral: float, size=CAR, rig: RigConfig = RIG) -> np.ndarray:
    """``(7,)`` lidar-frame box on the road ``distance`` m along camera K's axis, ``lateral`` m to its left,
    heading along the road (the fusion's own yaw prior, so lifts of it are exact in size and yaw)."""
    yaw_k = np.radians(rig.camera_yaws_deg[k])
    x = distance * np.cos(yaw_k) - lateral * np.sin(yaw_k)
    y = distance * np.sin(yaw_k) + lateral * np.cos(yaw_k)
    l, w, h = size
    return np.array([x, y, -rig.height_m + h / 2, l, w, h, float(road_yaw_prior(np.array([x, y])))])


def image_boxes(boxes_lidar: np.ndarray, k: int, calib=CALIB) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 4)`` 2D boxes of lidar boxes in image K and ``(N,)`` bool: some of it is in the image."""
    boxes_lidar = np.asarray(boxes_lidar, dtype=np.float64).reshape(-1, 7)
    cam = transform_points(calib.lidar_to_camera(k), box_corners(boxes_lidar))
    bbox, trunc, in_front = boxes_to_image_2d(cam, calib.intrinsics(k), 640, 480)
    return bbox, in_front & (trunc < 1.0)


def lidar(boxes, scores, types=None) -> LidarDetections:
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    return LidarDetections(boxes, np.asarray(scores, dtype=np.float64),
                           np.asarray(types if types is not None else ["Car"] * len(boxes), dtype="<U16"))


def camera(bbox, scores, types=None) -> CameraDetections:
    bbox = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    return CameraDetections(bbox, np.asarray(scores, dtype=np.float64),
                            np.asarray(types if types is not None else ["vehicle"] * len(bbox), dtype="<U16"))


def no_camera() -> CameraDetections:
    return CameraDetections.empty()
