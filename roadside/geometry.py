"""Frames and transforms of the roadside rig (the paper's Eqs. 1-6), box corners, yaw conventions.

Frames (all right-handed, metres):

* **world**: x east, y north, z up; the road surface is z = 0; the pole stands at the
  intersection centre. SUMO and the trimesh scene live here.
* **lidar**: origin at the LiDAR on the pole, z up, x along ``rig.lidar_yaw_deg`` from east.
  Point clouds (``velodyne/*.bin``) and ``label_velo`` boxes use it.
* **reference**: KITTI's rectified camera-0 axes at the LiDAR's origin: x right, y down,
  z forward (forward = the LiDAR's +x). ``Tr_velo_to_cam`` maps lidar -> reference, ``R0_rect``
  is the identity. KITTI label locations and ``rotation_y`` live here.
* **camera K**: x right, y down, z along camera K's optical axis. ``P_K = K_int [R_K | t_K]``
  maps reference -> pixels of image K (Eq. 1).

Boxes in the lidar (or world) frame are ``(..., 7)`` arrays ``(x, y, z, l, w, h, yaw)``:
``(x, y, z)`` the box centre, ``l`` along the heading, ``w`` across, ``h`` up, ``yaw`` in radians
counter-clockwise from +x. The paper's Eq. (10) lists ``[x, y, z, w, l, h, theta]``; the columns
are swapped only at that interface.
"""

from __future__ import annotations

import numpy as np

#: Lidar -> reference rotation: reference x = -lidar y, y = -lidar z, z = lidar x.
LIDAR_TO_REFERENCE_ROTATION = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def wrap_angle(angle_rad: np.ndarray | float) -> np.ndarray:
    """Wrap angles to ``[-pi, pi)``.

    >>> float(wrap_angle(3 * np.pi / 2))
    -1.5707963267948966
    """
    return (np.asarray(angle_rad, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi


def rotation_z(yaw_rad: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about +z, ``(..., 3, 3)``, counter-clockwise by ``yaw_rad`` (radians, ``(...)``)."""
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    zero, one = np.zeros_like(yaw), np.ones_like(yaw)
    return np.stack([np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)], -2)


def transform_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a rigid or affine transform to points.

    Args:
        matrix: ``(3, 4)`` or ``(4, 4)`` transform from frame A to frame B.
        points: ``(..., 3)`` points in frame A.

    Returns:
        ``(..., 3)`` points in frame B.

    >>> T = np.array([[0., -1, 0, 1], [1, 0, 0, 0], [0, 0, 1, 0]])
    >>> transform_points(T, np.array([1.0, 0.0, 0.0]))
    array([1., 1., 0.])
    """
    matrix = np.asarray(matrix, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def lidar_to_reference(points_lidar: np.ndarray, tr_velo_to_cam: np.ndarray) -> np.ndarray:
    """Points from the lidar frame to the reference camera frame (``Tr_velo_to_cam``, Eq. 6).

    Args:
        points_lidar: ``(..., 3)`` metres, lidar frame.
        tr_velo_to_cam: ``(3, 4)`` lidar -> reference transform.

    Returns:
        ``(..., 3)`` metres, reference frame (x right, y down, z forward).
    """
    return transform_points(tr_velo_to_cam, points_lidar)


def reference_to_lidar(points_ref: np.ndarray, tr_velo_to_cam: np.ndarray) -> np.ndarray:
    """Inverse of :func:`lidar_to_reference`: ``(..., 3)`` reference -> ``(..., 3)`` lidar, metres."""
    tr = np.asarray(tr_velo_to_cam, dtype=np.float64)
    rot, trans = tr[:3, :3], tr[:3, 3]
    return (np.asarray(points_ref, dtype=np.float64) - trans) @ rot


def camera_to_image(points_cam: np.ndarray, intrinsics: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole projection of camera-frame points to pixels (Eq. 5).

    Args:
        points_cam: ``(..., 3)`` metres, camera frame (x right, y down, z forward).
        intrinsics: ``(3, 3)`` matrix ``[[f/dx, 0, u0], [0, f/dy, v0], [0, 0, 1]]``.

    Returns:
        ``uv`` ``(..., 2)`` pixels and ``depth`` ``(...)`` metres along the optical axis; points with
        ``depth <= 0`` are behind the camera and their ``uv`` is meaningless.

    >>> K = np.array([[320., 0, 320], [0, 320, 240], [0, 0, 1]])
    >>> uv, z = camera_to_image(np.array([1.0, 0.5, 10.0]), K)
    >>> uv.round(1).tolist(), float(z)
    ([352.0, 256.0], 10.0)
    """
    return reference_to_image(points_cam, np.hstack([np.asarray(intrinsics, dtype=np.float64), np.zeros((3, 1))]))


def reference_to_image(points_ref: np.ndarray, projection: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project reference-frame points with a KITTI ``P`` matrix (Eqs. 1-4 with ``R0_rect = I``).

    Args:
        points_ref: ``(..., 3)`` metres, reference frame.
        projection: ``(3, 4)`` matrix ``P_K`` of camera K.

    Returns:
        ``uv`` ``(..., 2)`` pixels of image K (Eq. 4) and ``depth`` ``(...)``, the homogeneous
        ``Z_c`` of Eq. (3) (metres in front of camera K when ``P_K = K_int [R | t]``).
    """
    hom = transform_points(projection, points_ref)
    depth = hom[..., 2]
    safe = np.where(np.abs(depth) < 1e-9, 1e-9, depth)
    return hom[..., :2] / safe[..., None], depth


def lidar_to_rectified(points_lidar: np.ndarray, r0_rect: np.ndarray, tr_velo_to_cam: np.ndarray) -> np.ndarray:
    """``R0_rect Tr_velo_to_cam x``: ``(..., 3)`` lidar points -> ``(..., 3)`` rectified reference frame, metres.

    The camera-independent half of :func:`lidar_to_image`, for projecting the same points into several cameras.
    """
    return lidar_to_reference(points_lidar, tr_velo_to_cam) @ np.asarray(r0_rect, dtype=np.float64).T


def lidar_to_image(
    points_lidar: np.ndarray, projection: np.ndarray, r0_rect: np.ndarray, tr_velo_to_cam: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1): pixel = ``P_K R0_rect Tr_velo_to_cam x`` for ``(..., 3)`` lidar points.

    Returns ``uv`` ``(..., 2)`` pixels and ``depth`` ``(...)`` metres (see :func:`reference_to_image`).
    """
    return reference_to_image(lidar_to_rectified(points_lidar, r0_rect, tr_velo_to_cam), projection)


# --------------------------------------------------------------------------- boxes

#: Corner signs ``(l, w, h)`` of :func:`box_corners`: bottom face 0-3, then top face 4-7,
#: each face front-left, front-right, rear-right, rear-left.
CORNER_SIGNS = np.array(
    [[1, 1, -1], [1, -1, -1], [-1, -1, -1], [-1, 1, -1], [1, 1, 1], [1, -1, 1], [-1, -1, 1], [-1, 1, 1]],
    dtype=np.float64,
) * 0.5

#: The 12 edges of a box as pairs of corner indices of :func:`box_corners`.
BOX_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6], [3, 7]])


def box_corners(boxes: np.ndarray) -> np.ndarray:
    """The 8 corners of z-up boxes.

    Args:
        boxes: ``(..., 7)`` ``(x, y, z, l, w, h, yaw)``, centre in metres, yaw in radians
            counter-clockwise from +x, in a z-up frame (lidar or world).

    Returns:
        ``(..., 8, 3)`` corners in the same frame, ordered as :data:`CORNER_SIGNS`.

    >>> c = box_corners(np.array([0., 0, 1, 4, 2, 2, np.pi / 2]))
    >>> c[0].round(6).tolist()  # front-left-bottom: front is +y after a quarter turn
    [-1.0, 2.0, 0.0]
    """
    boxes = np.asarray(boxes, dtype=np.float64)
    local = CORNER_SIGNS * boxes[..., None, 3:6]
    rot = rotation_z(boxes[..., 6])
    return local @ np.swapaxes(rot, -1, -2) + boxes[..., None, 0:3]


def transform_boxes(boxes: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Move z-up boxes by a transform that rotates about z only (world <-> lidar).

    Args:
        boxes: ``(..., 7)`` ``(x, y, z, l, w, h, yaw)`` in frame A (centre, metres, radians).
        matrix: ``(4, 4)`` frame A -> frame B, rotation about z plus translation.

    Returns:
        ``(..., 7)`` boxes in frame B, yaw wrapped to ``[-pi, pi)``.
    """
    matrix = np.asarray(matrix, dtype=np.float64)
    if not np.allclose(matrix[2, :3], [0, 0, 1], atol=1e-9):
        raise ValueError("transform_boxes needs a transform that keeps z vertical")
    boxes = np.asarray(boxes, dtype=np.float64)
    out = boxes.copy()
    out[..., 0:3] = transform_points(matrix, boxes[..., 0:3])
    out[..., 6] = wrap_angle(boxes[..., 6] + np.arctan2(matrix[1, 0], matrix[0, 0]))
    return out


def box_bottom_centre(boxes: np.ndarray) -> np.ndarray:
    """``(..., 3)`` centre of the bottom face of ``(..., 7)`` z-up boxes (metres)."""
    boxes = np.asarray(boxes, dtype=np.float64)
    bottom = boxes[..., 0:3].copy()
    bottom[..., 2] -= boxes[..., 5] / 2
    return bottom


def yaw_to_rotation_y(yaw_rad: np.ndarray, tr_velo_to_cam: np.ndarray) -> np.ndarray:
    """Heading in the lidar frame (ccw from +x) to KITTI ``rotation_y`` in the reference frame.

    KITTI's ``rotation_y`` turns about the reference y axis (down); heading ``(cos r, 0, -sin r)``.
    For the level reference frame this is ``-yaw - pi/2``. ``(...)`` radians in and out, wrapped.
    """
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    heading = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], -1)
    d = heading @ np.asarray(tr_velo_to_cam, dtype=np.float64)[:3, :3].T
    return wrap_angle(np.arctan2(-d[..., 2], d[..., 0]))


def rotation_y_to_yaw(rotation_y: np.ndarray, tr_velo_to_cam: np.ndarray) -> np.ndarray:
    """Inverse of :func:`yaw_to_rotation_y`: ``(...)`` KITTI ``rotation_y`` -> lidar yaw, radians, wrapped."""
    ry = np.asarray(rotation_y, dtype=np.float64)
    heading_ref = np.stack([np.cos(ry), np.zeros_like(ry), -np.sin(ry)], -1)
    d = heading_ref @ np.asarray(tr_velo_to_cam, dtype=np.float64)[:3, :3]
    return wrap_angle(np.arctan2(d[..., 1], d[..., 0]))


def lidar_boxes_to_kitti(boxes: np.ndarray, tr_velo_to_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lidar-frame boxes to KITTI label fields in the reference frame.

    Args:
        boxes: ``(..., 7)`` ``(x, y, z, l, w, h, yaw)`` lidar frame (centre, metres, radians).
        tr_velo_to_cam: ``(3, 4)`` lidar -> reference (level: keeps the vertical vertical).

    Returns:
        ``location`` ``(..., 3)`` bottom centre in the reference frame (metres),
        ``dimensions`` ``(..., 3)`` KITTI order ``(h, w, l)`` (metres),
        ``rotation_y`` ``(...)`` radians.
    """
    boxes = np.asarray(boxes, dtype=np.float64)
    location = lidar_to_reference(box_bottom_centre(boxes), tr_velo_to_cam)
    dimensions = boxes[..., [5, 4, 3]]
    return location, dimensions, yaw_to_rotation_y(boxes[..., 6], tr_velo_to_cam)


def kitti_to_lidar_boxes(
    location: np.ndarray, dimensions_hwl: np.ndarray, rotation_y: np.ndarray, tr_velo_to_cam: np.ndarray
) -> np.ndarray:
    """Inverse of :func:`lidar_boxes_to_kitti`: KITTI label fields -> ``(..., 7)`` lidar-frame boxes.

    Args:
        location: ``(..., 3)`` bottom centre, reference frame, metres.
        dimensions_hwl: ``(..., 3)`` ``(h, w, l)`` metres.
        rotation_y: ``(...)`` radians.
        tr_velo_to_cam: ``(3, 4)`` lidar -> reference.
    """
    dims = np.asarray(dimensions_hwl, dtype=np.float64)
    bottom = reference_to_lidar(location, tr_velo_to_cam)
    centre = bottom.copy()
    centre[..., 2] += dims[..., 0] / 2
    yaw = rotation_y_to_yaw(rotation_y, tr_velo_to_cam)
    return np.concatenate([centre, dims[..., [2, 1, 0]], yaw[..., None]], -1)


def observation_angle(rotation_y: np.ndarray, location_cam: np.ndarray) -> np.ndarray:
    """KITTI ``alpha``: ``rotation_y - atan2(x, z)`` of the object seen from the camera.

    Args:
        rotation_y: ``(...)`` radians, about the y axis of the camera the location is given in.
        location_cam: ``(..., 3)`` metres, that camera's frame.
    """
    loc = np.asarray(location_cam, dtype=np.float64)
    return wrap_angle(np.asarray(rotation_y) - np.arctan2(loc[..., 0], loc[..., 2]))


def boxes_to_image_2d(
    corners_cam: np.ndarray, intrinsics: np.ndarray, width_px: int, height_px: int, near_m: float = 0.1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2D boxes of 3D boxes in an image: project the 8 corners (Eqs. 1-4), then clip.

    Box edges that cross the near plane ``z = near_m`` are cut there first, so boxes partly
    behind the camera still give the right extent. The box is then clipped to the image.

    Args:
        corners_cam: ``(N, 8, 3)`` corners in the camera frame (metres), as :func:`box_corners`.
        intrinsics: ``(3, 3)`` camera matrix.
        width_px, height_px: image size.
        near_m: near plane distance, metres.

    Returns:
        ``bbox`` ``(N, 4)`` ``(left, top, right, bottom)`` pixels, clipped to the image;
        ``truncation`` ``(N,)`` fraction of the unclipped box area outside the image (1 when
        the box is entirely behind the camera or off the image);
        ``in_front`` ``(N,)`` bool, some part of the box is in front of the near plane.
    """
    corners = np.asarray(corners_cam, dtype=np.float64)
    n = corners.shape[0]
    a, b = corners[:, BOX_EDGES[:, 0]], corners[:, BOX_EDGES[:, 1]]  # (N, 12, 3)
    za, zb = a[..., 2], b[..., 2]
    crosses = (za - near_m) * (zb - near_m) < 0
    t = np.where(crosses, (near_m - za) / np.where(crosses, zb - za, 1.0), 0.0)
    cut = a + t[..., None] * (b - a)
    candidates = np.concatenate([corners, cut], axis=1)  # (N, 20, 3)
    valid = np.concatenate([corners[..., 2] >= near_m, crosses], axis=1)
    uv, _ = camera_to_image(candidates, intrinsics)
    big = 1e12
    left = np.where(valid, uv[..., 0], big).min(1)
    top = np.where(valid, uv[..., 1], big).min(1)
    right = np.where(valid, uv[..., 0], -big).max(1)
    bottom = np.where(valid, uv[..., 1], -big).max(1)
    in_front = valid.any(1)
    raw = np.stack([left, top, right, bottom], -1)
    clipped = np.stack(
        [np.clip(left, 0, width_px), np.clip(top, 0, height_px), np.clip(right, 0, width_px), np.clip(bottom, 0, height_px)],
        -1,
    )
    raw_area = np.clip(raw[:, 2] - raw[:, 0], 0, None) * np.clip(raw[:, 3] - raw[:, 1], 0, None)
    clip_area = np.clip(clipped[:, 2] - clipped[:, 0], 0, None) * np.clip(clipped[:, 3] - clipped[:, 1], 0, None)
    truncation = np.where(in_front & (raw_area > 0), 1.0 - clip_area / np.where(raw_area > 0, raw_area, 1.0), 1.0)
    clipped[~in_front] = 0.0
    return clipped.reshape(n, 4), np.clip(truncation, 0.0, 1.0), in_front


def image_to_ground(
    uv: np.ndarray, intrinsics: np.ndarray, camera_to_frame: np.ndarray, ground_z: float
) -> tuple[np.ndarray, np.ndarray]:
    """Back-project pixels onto a horizontal ground plane: the inverse of Eq. (5) for road points.

    Each pixel defines a ray from the camera's optical centre through ``K^-1 [u, v, 1]``; the ray is
    moved into a z-up frame with the camera's pose and cut with the plane ``z = ground_z``.

    Args:
        uv: ``(..., 2)`` pixels ``(u, v)`` of the camera (u right, v down).
        intrinsics: ``(3, 3)`` camera matrix ``[[f/dx, 0, u0], [0, f/dy, v0], [0, 0, 1]]``.
        camera_to_frame: ``(3, 4)`` or ``(4, 4)`` pose: camera frame (x right, y down, z forward) ->
            a z-up frame (e.g. lidar or world), metres.
        ground_z: height of the ground plane in that frame, metres (the road is ``-rig.height_m``
            in the lidar frame, ``0`` in the world frame).

    Returns:
        ``points`` ``(..., 3)`` metres on the plane in the z-up frame, and ``valid`` ``(...)`` bool:
        the ray meets the plane in front of the camera. Rays at or above the horizon never meet it;
        their points are NaN.

    >>> K = np.array([[320.0, 0, 320], [0, 320, 240], [0, 0, 1]])
    >>> cam_to_lidar = np.array([[0.0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0]])  # level, looking along +x
    >>> p, ok = image_to_ground(np.array([[320.0, 240 + 320 * 3.17 / 20]]), K, cam_to_lidar, -3.17)
    >>> p.round(6).tolist(), ok.tolist()
    ([[20.0, 0.0, -3.17]], [True])
    """
    uv = np.asarray(uv, dtype=np.float64)
    pose = np.asarray(camera_to_frame, dtype=np.float64)
    rays_cam = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], -1) @ np.linalg.inv(
        np.asarray(intrinsics, dtype=np.float64)).T
    rays = rays_cam @ pose[:3, :3].T
    origin = pose[:3, 3]
    dz = rays[..., 2]
    safe = np.where(np.abs(dz) < 1e-12, -1e-12, dz)
    t = (ground_z - origin[2]) / safe
    valid = (np.abs(dz) >= 1e-12) & (t > 0)
    points = origin + t[..., None] * rays
    return np.where(valid[..., None], points, np.nan), valid


def points_in_boxes(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: which of ``(N, >=3)`` points lie inside any of ``(M, 7)`` boxes (lidar frame, metres).

    >>> pts = np.array([[10.0, 0.0, -2.4], [10.0, 1.5, -2.4], [12.0, 0.0, -2.4]])
    >>> points_in_boxes(pts, np.array([[10.0, 0.0, -2.4, 4.5, 1.8, 1.5, np.pi / 2]])).tolist()
    [True, True, False]
    """
    p = np.asarray(points, dtype=np.float64)[:, :3]
    inside = np.zeros(p.shape[0], dtype=bool)
    for x, y, z, l, w, h, yaw in np.asarray(boxes, dtype=np.float64).reshape(-1, 7):
        d = p - (x, y, z)
        near = np.flatnonzero(np.abs(d[:, 2]) <= h / 2)
        c, s = np.cos(yaw), np.sin(yaw)
        u = c * d[near, 0] + s * d[near, 1]
        v = -s * d[near, 0] + c * d[near, 1]
        inside[near[(np.abs(u) <= l / 2) & (np.abs(v) <= w / 2)]] = True
    return inside
