"""Camera views: images with 2D boxes, and 3D boxes projected with Eqs. (1)-(4)."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.patches import Rectangle

from roadside.geometry import BOX_EDGES, box_corners, camera_to_image, lidar_to_reference, transform_points
from roadside.kitti.calib import Calib


def project_box_edges(boxes_lidar: np.ndarray, calib: Calib, k: int, near_m: float = 0.2) -> np.ndarray:
    """The 12 edges of each box in image K's pixels, cut at the near plane.

    Args:
        boxes_lidar: ``(N, 7)`` ``(x, y, z, l, w, h, yaw)`` lidar frame.
        calib: the frame's calibration; ``k`` the camera.

    Returns:
        ``(N, 12, 2, 2)`` segment end points ``(u, v)``; segments wholly behind the camera are NaN.
    """
    corners = lidar_to_reference(box_corners(np.asarray(boxes_lidar, dtype=np.float64).reshape(-1, 7)),
                                 calib.Tr_velo_to_cam)
    cam = transform_points(calib.reference_to_camera(k), corners)  # (N, 8, 3)
    a, b = cam[:, BOX_EDGES[:, 0]], cam[:, BOX_EDGES[:, 1]]
    za, zb = a[..., 2:3], b[..., 2:3]

    def cut(p, q, zp, zq):  # move p along p->q onto the near plane
        t = (near_m - zp) / np.where(np.abs(zq - zp) < 1e-9, 1e-9, zq - zp)
        return np.where(zp < near_m, p + np.clip(t, 0, 1) * (q - p), p)

    a2, b2 = cut(a, b, za, zb), cut(b, a, zb, za)
    behind = ((za < near_m) & (zb < near_m))[..., 0]
    uv_a, _ = camera_to_image(a2, calib.intrinsics(k))
    uv_b, _ = camera_to_image(b2, calib.intrinsics(k))
    seg = np.stack([uv_a, uv_b], axis=-2)
    seg[behind] = np.nan
    return seg


def draw_image_with_boxes(ax, image: np.ndarray, bbox: np.ndarray | None = None, boxes_lidar: np.ndarray | None = None,
                          calib: Calib | None = None, k: int = 0, color_2d: str = "lime", color_3d: str = "red",
                          points_uv: np.ndarray | None = None, title: str | None = None):
    """Show ``image`` with 2D boxes ``(M, 4)`` (left top right bottom px), projected 3D boxes ``(N, 7)``
    and/or marked pixels ``(P, 2)``. Returns ``ax``."""

    ax.imshow(image)
    h, w = image.shape[:2]
    if boxes_lidar is not None and len(boxes_lidar):
        segs = project_box_edges(boxes_lidar, calib, k).reshape(-1, 2, 2)
        segs = segs[~np.isnan(segs).any(axis=(1, 2))]
        ax.add_collection(LineCollection(segs, colors=color_3d, linewidths=1.0))
    if bbox is not None:
        for left, top, right, bottom in np.asarray(bbox).reshape(-1, 4):
            ax.add_patch(Rectangle((left, top), right - left, bottom - top, fill=False, edgecolor=color_2d, lw=1.2))
    if points_uv is not None and len(points_uv):
        ax.scatter(points_uv[:, 0], points_uv[:, 1], s=14, c=color_3d, marker="o", edgecolors="white", linewidths=0.5)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)
    return ax
