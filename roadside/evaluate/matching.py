"""Greedy assignment of queries to candidates, batched over frames and over score thresholds.

Both protocols assign greedily inside each frame: KITTI walks the ground-truth objects in file
order and gives each the best still-free detection; COCO walks the detections by falling score
and gives each the best still-free ground truth. The walk is sequential inside a frame but
independent across frames, so step ``s`` processes the ``s``-th query of *every* frame at once,
and every row of a threshold table (KITTI's 41 score thresholds, COCO's 10 IoU thresholds) at
once: the Python loop runs over the longest frame's query count, everything else is numpy.

The caller lists the candidate pairs (query, candidate) that could match at all and sorts them by
``(step, query, priority)``; a query takes its first pair, in that order, whose candidate is
active in that row and not already taken (unless the candidate is reusable, as COCO crowd
regions are).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Assignment:
    """Result of :func:`greedy_assign` over ``T`` rows.

    Attributes:
        chosen: ``(T, num_queries)`` int, the candidate each query took, -1 for none.
        taken: ``(T, num_candidates)`` bool, candidates taken by some query.
    """

    chosen: np.ndarray
    taken: np.ndarray


def greedy_assign(
    pair_query: np.ndarray,
    pair_cand: np.ndarray,
    pair_step: np.ndarray,
    num_queries: int,
    num_candidates: int,
    num_rows: int = 1,
    cand_active: np.ndarray | None = None,
    pair_value: np.ndarray | None = None,
    value_min: np.ndarray | None = None,
    reusable: np.ndarray | None = None,
) -> Assignment:
    """Greedy matching of queries to candidates, sequential in ``pair_step`` order.

    Args:
        pair_query: ``(P,)`` query index of each candidate pair.
        pair_cand: ``(P,)`` candidate index of each pair.
        pair_step: ``(P,)`` processing step of the pair's query (its rank inside its frame);
            pairs must be sorted by ``(pair_step, pair_query, priority)``, and two queries of one
            step must never share a candidate (they belong to different frames).
        num_queries: number of queries.
        num_candidates: number of candidates.
        num_rows: ``T``, rows of the threshold table.
        cand_active: optional ``(T, num_candidates)`` bool, candidates usable in each row.
        pair_value: optional ``(P,)`` value of each pair (an IoU) ...
        value_min: ... and ``(T,)`` minimum per row: pair ``k`` is usable in row ``t`` only if
            ``pair_value[k] >= value_min[t]``.
        reusable: optional ``(num_candidates,)`` bool, candidates that stay free when taken.

    Returns:
        :class:`Assignment` with ``chosen`` ``(T, num_queries)`` and ``taken`` ``(T, num_candidates)``.

    >>> # two queries of one frame compete for candidate 0; query 0 goes first and wins it
    >>> a = greedy_assign(np.array([0, 1, 1]), np.array([0, 0, 1]), np.array([0, 1, 1]), 2, 2)
    >>> a.chosen.tolist(), a.taken.tolist()
    ([[0, 1]], [[True, True]])
    """
    pair_query = np.asarray(pair_query, dtype=np.int64)
    pair_cand = np.asarray(pair_cand, dtype=np.int64)
    pair_step = np.asarray(pair_step, dtype=np.int64)
    chosen = np.full((num_rows, num_queries), -1, dtype=np.int64)
    taken = np.zeros((num_rows, num_candidates), dtype=bool)
    if pair_query.size == 0:
        return Assignment(chosen, taken)
    if np.any(np.diff(pair_step) < 0):
        raise ValueError("pairs must be sorted by step")
    bounds = np.flatnonzero(np.r_[True, pair_step[1:] != pair_step[:-1], True])
    keep_free = np.zeros(num_candidates, dtype=bool) if reusable is None else np.asarray(reusable, dtype=bool)
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        q = pair_query[lo:hi]
        c = pair_cand[lo:hi]
        avail = ~taken[:, c]  # (T, Ps)
        if cand_active is not None:
            avail &= cand_active[:, c]
        if pair_value is not None:
            avail &= pair_value[lo:hi][None, :] >= value_min[:, None]
        rows, cols = np.nonzero(avail)  # row-major: by row, then pair order
        if rows.size == 0:
            continue
        group = np.cumsum(np.r_[True, q[1:] != q[:-1]]) - 1  # query id within the step
        key = rows * (group[-1] + 1) + group[cols]
        first = np.r_[True, key[1:] != key[:-1]]
        rows, cols = rows[first], cols[first]
        chosen[rows, q[cols]] = c[cols]
        hold = ~keep_free[c[cols]]
        taken[rows[hold], c[cols][hold]] = True
    return Assignment(chosen, taken)


def frame_pairs(count_a: np.ndarray, count_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every same-frame pair of two object lists concatenated frame by frame.

    Args:
        count_a: ``(F,)`` objects of list a in each frame (list a holds frame 0's, then frame 1's...).
        count_b: ``(F,)`` objects of list b in each frame.

    Returns:
        ``ia``, ``ib``: ``(sum(count_a * count_b),)`` global indices into a and b, frame by frame,
        a-major inside a frame.

    >>> ia, ib = frame_pairs(np.array([2, 1]), np.array([1, 2]))
    >>> ia.tolist(), ib.tolist()
    ([0, 1, 2, 2], [0, 0, 1, 2])
    """
    count_a = np.asarray(count_a, dtype=np.int64)
    count_b = np.asarray(count_b, dtype=np.int64)
    per_frame = count_a * count_b
    total = int(per_frame.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    frame = np.repeat(np.arange(len(count_a)), per_frame)
    start_pair = np.cumsum(per_frame) - per_frame
    local = np.arange(total) - start_pair[frame]
    width = count_b[frame]
    start_a = np.cumsum(count_a) - count_a
    start_b = np.cumsum(count_b) - count_b
    return start_a[frame] + local // width, start_b[frame] + local % width
