"""Box encoding against anchors (SECOND / PointPillars) and the direction bins; numpy or torch alike.

With anchor ``a`` and its diagonal ``d = sqrt(l_a^2 + w_a^2)``, a box ``g`` is encoded as
``dx = (x_g - x_a) / d, dy = (y_g - y_a) / d, dz = (z_g - z_a) / h_a, dl = log(l_g / l_a),
dw = log(w_g / w_a), dh = log(h_g / h_a), dyaw = yaw_g - yaw_a``. The box loss compares ``dyaw``
through ``sin(pred - target)`` (:func:`roadside.detect3d.pointpillars.loss.sin_difference`), blind to a half turn;
the direction classifier decides which half: bin ``floor(((yaw - offset) mod 2 pi) / pi)``.
"""

from __future__ import annotations

import math

import numpy as np
import torch


def _xp(x):
    return torch if isinstance(x, torch.Tensor) else np


def encode_boxes(boxes, anchors):
    """``(..., 7)`` boxes to ``(..., 7)`` regression targets against ``(..., 7)`` anchors (lidar frame).

    >>> a = np.array([[0., 0, -2.4, 4, 2, 1.5, 0]])
    >>> encode_boxes(a, a).tolist()
    [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
    """
    xp = _xp(boxes)
    diag = xp.sqrt(anchors[..., 3] ** 2 + anchors[..., 4] ** 2)
    return xp.stack([
        (boxes[..., 0] - anchors[..., 0]) / diag,
        (boxes[..., 1] - anchors[..., 1]) / diag,
        (boxes[..., 2] - anchors[..., 2]) / anchors[..., 5],
        xp.log(boxes[..., 3] / anchors[..., 3]),
        xp.log(boxes[..., 4] / anchors[..., 4]),
        xp.log(boxes[..., 5] / anchors[..., 5]),
        boxes[..., 6] - anchors[..., 6],
    ], -1)


def decode_boxes(deltas, anchors):
    """Inverse of :func:`encode_boxes`: ``(..., 7)`` deltas and anchors to ``(..., 7)`` boxes (yaw unwrapped)."""
    xp = _xp(deltas)
    diag = xp.sqrt(anchors[..., 3] ** 2 + anchors[..., 4] ** 2)
    return xp.stack([
        deltas[..., 0] * diag + anchors[..., 0],
        deltas[..., 1] * diag + anchors[..., 1],
        deltas[..., 2] * anchors[..., 5] + anchors[..., 2],
        xp.exp(deltas[..., 3]) * anchors[..., 3],
        xp.exp(deltas[..., 4]) * anchors[..., 4],
        xp.exp(deltas[..., 5]) * anchors[..., 5],
        deltas[..., 6] + anchors[..., 6],
    ], -1)


def direction_bins(yaw, offset: float):
    """``(...)`` direction bin (0 or 1, int64) of yaw angles (radians): ``floor(((yaw - offset) mod 2pi) / pi)``.

    >>> direction_bins(np.array([0.0, np.pi, 1.0]), np.pi / 4).tolist()
    [1, 0, 0]
    """
    xp = _xp(yaw)
    b = xp.floor(xp.remainder(yaw - offset, 2 * math.pi) / math.pi)
    b = b.long() if xp is torch else b.astype(np.int64)
    return xp.clip(b, 0, 1) if xp is np else b.clamp(0, 1)


def apply_direction(yaw, bins, offset: float):
    """Put regressed yaws (known up to a half turn) into the half of direction ``bins``; wrapped to [-pi, pi).

    >>> yaw = np.array([0.3, 0.3 + np.pi, -2.0])
    >>> apply_direction(yaw, direction_bins(yaw, np.pi / 4), np.pi / 4).round(6).tolist()
    [0.3, -2.841593, -2.0]
    """
    xp = _xp(yaw)
    within = xp.remainder(yaw - offset, math.pi)  # [0, pi)
    out = within + offset + math.pi * bins
    return xp.remainder(out + math.pi, 2 * math.pi) - math.pi
