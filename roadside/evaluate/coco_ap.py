"""COCO-style AP for 2D boxes: AP50 and AP50:95 over 101 recall points, as pycocotools computes it.

Per frame, detections are taken by falling score (at most ``max_dets``, 100); each takes the
free ground truth of highest IoU ``>=`` the threshold, counted objects before crowd regions
(crowd regions may take any number of detections; a detection on one is ignored). Over all
frames the detections are ranked by score, precision is made monotone from the right and read at
recall 0, 0.01, ..., 1; AP averages those 101 values, AP50:95 also the ten IoU thresholds
0.50, 0.55, ..., 0.95. Crowd IoU is the intersection over the detection's area.

This is the number ultralytics reports as mAP50 / mAP50-95 (which uses the same 101-point
interpolation), computed here from the KITTI label files so both detectors are scored alike.
In :func:`roadside.evaluate.evaluator.evaluate` the crowd regions are KITTI's ``DontCare``
boxes and the class's neighbouring types; there is no difficulty filter (COCO has none).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from roadside.evaluate.iou import intersection_over_first_2d_pairs, iou_2d_pairs
from roadside.evaluate.matching import frame_pairs, greedy_assign

#: pycocotools' thresholds, built the way it builds them (bit-identical).
IOU_THRESHOLDS = np.linspace(0.5, 0.95, int(np.round((0.95 - 0.5) / 0.05)) + 1, endpoint=True)
RECALL_THRESHOLDS = np.linspace(0.0, 1.00, int(np.round((1.00 - 0.0) / 0.01)) + 1, endpoint=True)


@dataclass(frozen=True)
class CocoAP:
    """COCO-style AP of one class.

    Attributes:
        ap50: AP at IoU 0.5, percent (NaN without counted ground truth).
        ap50_95: AP averaged over IoU 0.50:0.05:0.95, percent.
        precision: ``(10, 101)`` interpolated precision per IoU threshold and recall point
            (-1 without counted ground truth, as pycocotools).
        recall: ``(10,)`` final recall per IoU threshold.
    """

    ap50: float
    ap50_95: float
    precision: np.ndarray
    recall: np.ndarray


def _ranks(frame: np.ndarray, score: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Order by (frame, falling score, index) and each detection's rank inside its frame."""
    n = len(score)
    order = np.lexsort((np.arange(n), -score, frame))
    f = frame[order]
    start = np.flatnonzero(np.r_[True, f[1:] != f[:-1]]) if n else np.zeros(0, dtype=np.int64)
    first = np.zeros(n, dtype=np.int64)
    first[start] = start
    first = np.maximum.accumulate(first) if n else first
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n) - first
    return order, rank


def coco_precision(
    pair_det: np.ndarray,
    pair_gt: np.ndarray,
    pair_iou: np.ndarray,
    det_frame: np.ndarray,
    det_score: np.ndarray,
    gt_crowd: np.ndarray,
    max_dets: int = 100,
) -> CocoAP:
    """COCO AP from same-frame pairs.

    Args:
        pair_det: ``(P,)`` detection index of each pair (detections and ground truth of one
            frame; pairs with IoU below 0.5 may be left out).
        pair_gt: ``(P,)`` ground-truth index.
        pair_iou: ``(P,)`` IoU (intersection over the detection's area for crowd regions).
        det_frame: ``(D,)`` frame of each detection (frames in evaluation order).
        det_score: ``(D,)`` scores.
        gt_crowd: ``(G,)`` bool, crowd (ignore) regions.
        max_dets: detections per frame considered, by score.

    Returns:
        :class:`CocoAP`.
    """
    det_frame = np.asarray(det_frame, dtype=np.int64)
    det_score = np.asarray(det_score, dtype=np.float64)
    gt_crowd = np.asarray(gt_crowd, dtype=bool)
    pair_det = np.asarray(pair_det, dtype=np.int64)
    pair_gt = np.asarray(pair_gt, dtype=np.int64)
    pair_iou = np.asarray(pair_iou, dtype=np.float64)
    nd, ng, nt = len(det_score), len(gt_crowd), len(IOU_THRESHOLDS)
    order, rank = _ranks(det_frame, det_score)
    kept = rank < max_dets
    keep = kept[pair_det] & (pair_iou >= IOU_THRESHOLDS[0])
    d, g, v = pair_det[keep], pair_gt[keep], pair_iou[keep]
    # pycocotools scans ground truth counted-first, keeping the last of equal best IoUs.
    srt = np.lexsort((-g, -v, gt_crowd[g], d, rank[d]))
    d, g, v = d[srt], g[srt], v[srt]
    result = greedy_assign(d, g, rank[d], nd, ng, nt, pair_value=v,
                           value_min=np.minimum(IOU_THRESHOLDS, 1 - 1e-10), reusable=gt_crowd)
    matched = result.chosen >= 0
    ignored = matched & np.r_[gt_crowd, False][np.where(matched, result.chosen, ng)]

    npig = int(np.sum(~gt_crowd))
    precision = -np.ones((nt, len(RECALL_THRESHOLDS)))
    recall = -np.ones(nt)
    if npig == 0:
        return CocoAP(float("nan"), float("nan"), precision, recall)
    seq = order[kept[order]]  # frame by frame, by score inside a frame
    seq = seq[np.argsort(-det_score[seq], kind="mergesort")]
    m, ig = matched[:, seq], ignored[:, seq]
    tp_sum = np.cumsum(m & ~ig, axis=1).astype(np.float64)
    fp_sum = np.cumsum(~m & ~ig, axis=1).astype(np.float64)
    n = len(seq)
    for t in range(nt):
        if n == 0:
            precision[t] = 0.0
            recall[t] = 0.0
            continue
        rc = tp_sum[t] / npig
        pr = tp_sum[t] / (fp_sum[t] + tp_sum[t] + np.spacing(1))
        pr = np.maximum.accumulate(pr[::-1])[::-1]
        inds = np.searchsorted(rc, RECALL_THRESHOLDS, side="left")
        precision[t] = np.where(inds < n, pr[np.minimum(inds, n - 1)], 0.0)
        recall[t] = rc[-1]
    return CocoAP(ap50=float(precision[0].mean() * 100), ap50_95=float(precision.mean() * 100),
                  precision=precision, recall=recall)


def _same_frame_overlaps(det: np.ndarray, gt: np.ndarray, det_counts: np.ndarray, gt_counts: np.ndarray,
                         gt_crowd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ia, ib = frame_pairs(det_counts, gt_counts)
    a, b = det[ia], gt[ib]
    value = np.where(gt_crowd[ib], intersection_over_first_2d_pairs(a, b), iou_2d_pairs(a, b))
    keep = value > 0
    return ia[keep], ib[keep], value[keep]


def coco_ap(
    gt_boxes: Sequence[np.ndarray],
    det_boxes: Sequence[np.ndarray],
    det_scores: Sequence[np.ndarray],
    gt_crowd: Sequence[np.ndarray] | None = None,
    max_dets: int = 100,
) -> CocoAP:
    """COCO-style AP of one class over frames.

    Args:
        gt_boxes: per frame ``(N_f, 4)`` ``(left, top, right, bottom)`` pixels.
        det_boxes: per frame ``(M_f, 4)``.
        det_scores: per frame ``(M_f,)``.
        gt_crowd: per frame ``(N_f,)`` bool crowd flags (default none).
        max_dets: detections per frame considered.

    Returns:
        :class:`CocoAP` (AP in percent).

    >>> gt = [np.array([[0., 0, 10, 10]])]
    >>> r = coco_ap(gt, [np.array([[0., 0, 10, 10], [50., 50, 60, 60]])], [np.array([0.9, 0.8])])
    >>> round(r.ap50, 4), round(r.ap50_95, 4)
    (100.0, 100.0)
    """
    if not (len(gt_boxes) == len(det_boxes) == len(det_scores)):
        raise ValueError(f"need one entry per frame: {len(gt_boxes)} ground truth, {len(det_boxes)} detection "
                         f"and {len(det_scores)} score arrays")
    gts = [np.asarray(b, dtype=np.float64).reshape(-1, 4) for b in gt_boxes]
    dets = [np.asarray(b, dtype=np.float64).reshape(-1, 4) for b in det_boxes]
    scores = [np.asarray(s, dtype=np.float64).reshape(-1) for s in det_scores]
    for i, (d, s) in enumerate(zip(dets, scores)):
        if len(d) != len(s):
            raise ValueError(f"frame {i}: {len(d)} detection boxes but {len(s)} scores")
    crowd = (np.zeros(sum(len(g) for g in gts), dtype=bool) if gt_crowd is None
             else np.concatenate([np.asarray(c, dtype=bool).reshape(-1) for c in gt_crowd] + [np.zeros(0, bool)]))
    gt_counts = np.array([len(g) for g in gts], dtype=np.int64)
    det_counts = np.array([len(d) for d in dets], dtype=np.int64)
    if len(crowd) != gt_counts.sum():
        raise ValueError("gt_crowd must give one flag per ground-truth box")
    gt_all = np.concatenate(gts + [np.zeros((0, 4))])
    det_all = np.concatenate(dets + [np.zeros((0, 4))])
    ia, ib, value = _same_frame_overlaps(det_all, gt_all, det_counts, gt_counts, crowd)
    det_frame = np.repeat(np.arange(len(dets)), det_counts)
    return coco_precision(ia, ib, value, det_frame, np.concatenate(scores + [np.zeros(0)]), crowd, max_dets)
