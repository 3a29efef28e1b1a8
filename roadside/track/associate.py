"""Gated optimal assignment of detections to tracks (``scipy.optimize.linear_sum_assignment``).

Cost of a pair: the negative log-likelihood of the detection under the track's prediction,
``d2 + log det S`` (``d2`` the squared Mahalanobis distance of the innovation, ``S`` its
covariance; :func:`roadside.track.motion.pairwise_mahalanobis`). The ``log det S`` term keeps an
uncertain track (a camera-only one far out, a long coast) from winning a detection only because
its wide covariance makes every distance look small. A pair is allowed when ``d2 <= gate_chi2``
and the centres lie within ``gate_max_m``; the assignment maximises the number of allowed pairs,
then minimises their total cost, and never returns a pair that is not allowed.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

#: Cost of a pair that is not allowed: larger than any sum of allowed costs the tracker meets.
_FORBIDDEN = 1e9


def gated_assignment(cost: np.ndarray, allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Optimal one-to-one pairs among the allowed ones.

    Args:
        cost: ``(T, D)`` cost of each track-detection pair (any finite values where allowed).
        allowed: ``(T, D)`` bool, the gate.

    Returns:
        ``track_rows`` ``(M,)`` and ``det_cols`` ``(M,)`` int, the assigned pairs (all allowed).

    >>> c = np.array([[1.0, 0.5], [0.2, 9.0]])
    >>> [a.tolist() for a in gated_assignment(c, np.array([[True, True], [True, False]]))]
    [[0, 1], [1, 0]]
    """
    cost = np.asarray(cost, dtype=np.float64)
    allowed = np.asarray(allowed, dtype=bool)
    if cost.size == 0 or not allowed.any():
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    rows = np.flatnonzero(allowed.any(axis=1))  # only tracks and detections with a candidate enter
    cols = np.flatnonzero(allowed.any(axis=0))
    sub = np.where(allowed[np.ix_(rows, cols)], cost[np.ix_(rows, cols)], _FORBIDDEN)
    r, c = linear_sum_assignment(sub)
    ok = allowed[rows[r], cols[c]]
    return rows[r[ok]].astype(np.int64), cols[c[ok]].astype(np.int64)
