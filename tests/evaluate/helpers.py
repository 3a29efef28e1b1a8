"""Label builders shared by the evaluator tests."""

from __future__ import annotations

import numpy as np

from roadside.evaluate.evaluator import RIG_TR_VELO_TO_CAM
from roadside.kitti.labels import KittiLabels


def labels_2d(bbox, types=None, occluded=None, truncated=None, score=None) -> KittiLabels:
    """Labels with only the 2D fields set (3D fields a dummy 1 m box 10 m ahead)."""
    bbox = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    n = len(bbox)
    return KittiLabels(
        type=np.asarray(types if types is not None else ["Car"] * n, dtype="<U16"),
        truncated=np.zeros(n) if truncated is None else np.asarray(truncated, dtype=np.float64),
        occluded=np.zeros(n, dtype=np.int64) if occluded is None else np.asarray(occluded, dtype=np.int64),
        alpha=np.zeros(n), bbox=bbox, dimensions=np.ones((n, 3)), location=np.tile([0.0, 1.0, 10.0], (n, 1)),
        rotation_y=np.zeros(n), score=None if score is None else np.asarray(score, dtype=np.float64),
    )


def labels_3d(boxes, types=None, score=None) -> KittiLabels:
    """Labels from ``(N, 7)`` lidar-frame boxes (the rig's transform), 2D fields zero as in label_velo."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    return KittiLabels.from_lidar_boxes(boxes, RIG_TR_VELO_TO_CAM, types if types is not None else ["Car"] * len(boxes),
                                        score=score)


def grid_boxes(n: int, height: float = 50.0, width: float = 30.0, gap: float = 10.0) -> np.ndarray:
    """``(n, 4)`` disjoint 2D boxes on a grid, ``height`` px tall."""
    cols = 15
    i = np.arange(n)
    left = (i % cols) * (width + gap)
    top = (i // cols) * (height + gap)
    return np.stack([left, top, left + width, top + height], -1)


def ring_boxes(n: int, radius_m: float, length: float = 4.5, width: float = 1.9) -> np.ndarray:
    """``(n, 7)`` disjoint vehicle boxes on a circle of ``radius_m`` about the LiDAR."""
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([radius_m * np.cos(phi), radius_m * np.sin(phi), np.full(n, -2.4), np.full(n, length),
                     np.full(n, width), np.full(n, 1.5), phi + np.pi / 2], -1)
