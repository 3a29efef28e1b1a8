"""Association of the paper's fusion: LiDAR box centres into each image, containment in the 2D boxes.

Eq. (6) moves the centre of each 3D box from the lidar frame into camera K's frame with the
extrinsic matrix ``K2 = [R T; 0 1]`` (:meth:`roadside.kitti.calib.Calib.lidar_to_camera`, kept in
:class:`~roadside.fusion.sensors.CameraGeometry`), Eq. (5)
projects it to pixels with the intrinsics. A LiDAR box is a *candidate* for a 2D box of camera K
when its centre lies in front of the camera (depth > :data:`NEAR_M`) and its pixel lies inside the
2D box (edges included) -- the paper's "logical containment relationship".

One-to-one rule (:func:`assign`), per camera: among the candidate pairs an optimal assignment
(``scipy.optimize.linear_sum_assignment``) picks the pairs that

1. match as many LiDAR boxes to 2D boxes as possible (each 2D box used once, each LiDAR box once
   per camera), then
2. use the 2D boxes of highest total score, with
3. the nearness of each projected centre to its 2D box's centre (one minus the distance over the
   box's half-diagonal, weighted :data:`CLOSENESS_WEIGHT`) breaking ties.

So one 2D box containing two projected centres (a car occluding another one behind it) takes the
centre nearer its middle, and a centre inside two overlapping 2D boxes goes to the more confident
one unless that would leave another LiDAR box unmatched. A LiDAR box may match one 2D box in each
camera whose image it appears in (an object on the border of two images).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from roadside.fusion.sensors import CameraGeometry
from roadside.geometry import camera_to_image, transform_points

#: A centre must lie at least this far in front of the camera (metres) to be projected.
NEAR_M = 0.1
#: Weight of the centre nearness (in [0, 1]) against the 2D score (in [0, 1]) in :func:`assign`.
CLOSENESS_WEIGHT = 0.01


def project_centres(boxes_lidar: np.ndarray, camera: CameraGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (6) then (5): box centres to pixels of camera K.

    Args:
        boxes_lidar: ``(N, 7)`` ``(x, y, z, l, w, h, yaw)`` lidar frame (metres, radians).
        camera: camera K's intrinsics and extrinsics (``SensorGeometry.of(calib, rig).cameras[k]``).

    Returns:
        ``uv`` ``(N, 2)`` pixels of image K and ``depth`` ``(N,)`` metres along camera K's optical
        axis (``<= 0``: behind the camera; ``uv`` is then meaningless).
    """
    centres = np.asarray(boxes_lidar, dtype=np.float64).reshape(-1, 7)[:, :3]
    cam = transform_points(camera.lidar_to_camera, centres)  # Eq. (6)
    return camera_to_image(cam, camera.intrinsics)  # Eq. (5)


def containment(uv: np.ndarray, depth: np.ndarray, bbox: np.ndarray, near_m: float = NEAR_M) -> np.ndarray:
    """``(N, M)`` bool: projected centre ``n`` (in front of the camera) lies inside 2D box ``m``.

    Args:
        uv: ``(N, 2)`` pixels; depth: ``(N,)`` metres; bbox: ``(M, 4)`` ``left top right bottom``.

    >>> containment(np.array([[5.0, 5.0], [5.0, 5.0]]), np.array([10.0, -10.0]), np.array([[0.0, 0, 10, 10]]))
    array([[ True],
           [False]])
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    bbox = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    u, v = uv[:, 0:1], uv[:, 1:2]
    inside = (u >= bbox[None, :, 0]) & (u <= bbox[None, :, 2]) & (v >= bbox[None, :, 1]) & (v <= bbox[None, :, 3])
    return inside & (np.asarray(depth).reshape(-1, 1) > near_m)


def centre_closeness(uv: np.ndarray, bbox: np.ndarray) -> np.ndarray:
    """``(N, M)`` in [0, 1]: 1 at the 2D box's centre, 0 at its corners (distance over half-diagonal)."""
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    bbox = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    centre = (bbox[:, :2] + bbox[:, 2:]) / 2
    half_diag = np.maximum(0.5 * np.hypot(bbox[:, 2] - bbox[:, 0], bbox[:, 3] - bbox[:, 1]), 1e-9)
    dist = np.linalg.norm(uv[:, None, :] - centre[None, :, :], axis=-1)
    return np.clip(1.0 - dist / half_diag[None, :], 0.0, 1.0)


def assign(candidates: np.ndarray, camera_scores: np.ndarray, closeness: np.ndarray) -> np.ndarray:
    """One-to-one matching of LiDAR boxes to 2D boxes of one camera (rule in the module docstring).

    Args:
        candidates: ``(N, M)`` bool, LiDAR box ``n`` may match 2D box ``m`` (:func:`containment`).
        camera_scores: ``(M,)`` 2D detection scores in [0, 1].
        closeness: ``(N, M)`` in [0, 1] (:func:`centre_closeness`).

    Returns:
        ``(N,)`` int, the 2D box each LiDAR box matched, -1 for none.

    >>> # LiDAR 0's centre is in boxes 0 and 1, LiDAR 1's only in box 0: both get one
    >>> assign(np.array([[True, True], [True, False]]), np.array([0.9, 0.6]), np.full((2, 2), 0.5)).tolist()
    [1, 0]
    """

    candidates = np.asarray(candidates, dtype=bool)
    n, m = candidates.shape
    out = np.full(n, -1, dtype=np.int64)
    if not candidates.any():
        return out
    # one more pair outweighs any sum of the per-pair terms (each at most 1 + CLOSENESS_WEIGHT)
    per_pair = (1.0 + CLOSENESS_WEIGHT) * (min(n, m) + 1)
    weight = per_pair + np.asarray(camera_scores, dtype=np.float64)[None, :] + CLOSENESS_WEIGHT * np.asarray(closeness)
    weight = np.where(candidates, weight, 0.0)
    rows, cols = linear_sum_assignment(weight, maximize=True)
    ok = candidates[rows, cols]
    out[rows[ok]] = cols[ok]
    return out


def associate_camera(boxes_lidar: np.ndarray, bbox: np.ndarray, camera_scores: np.ndarray,
                     camera: CameraGeometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's association for camera K: project, test containment, assign one-to-one.

    Returns ``match`` ``(N,)`` (2D box index or -1), and the projections ``uv`` ``(N, 2)``, ``depth`` ``(N,)``.
    """
    uv, depth = project_centres(boxes_lidar, camera)
    bbox = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    if len(bbox) == 0 or len(uv) == 0:
        return np.full(len(uv), -1, dtype=np.int64), uv, depth
    cand = containment(uv, depth, bbox)
    return assign(cand, camera_scores, centre_closeness(uv, bbox)), uv, depth
