"""A slow, literal re-statement of the KITTI devkit's loops (cleanData, computeStatistics,
getThresholds, eval_class), one frame and one threshold at a time, to check the vectorised
evaluator against. Written from the devkit's published algorithm; plain Python on purpose."""

from __future__ import annotations

import numpy as np

MIN_HEIGHT = [40, 25, 25]
MAX_OCCLUSION = [0, 1, 2]
MAX_TRUNCATION = [0.15, 0.3, 0.5]
NO_DETECTION = -10000000.0


def clean_frame(gt: dict, det: dict, members, neighbours, level=None, band=None):
    """Ignore flags of one frame. ``level`` (0..2) for KITTI difficulty or ``band`` (lo, hi) on distance."""
    ign_gt, ign_det = [], []
    members = [m.lower() for m in members]
    neighbours = [n.lower() for n in neighbours]
    for i in range(len(gt["type"])):
        name = gt["type"][i].lower()
        valid = 1 if name in members else (0 if name in neighbours else -1)
        if level is not None:
            height = gt["bbox"][i][3] - gt["bbox"][i][1]
            ignore = (gt["occluded"][i] > MAX_OCCLUSION[level] or gt["truncated"][i] > MAX_TRUNCATION[level]
                      or height <= MIN_HEIGHT[level])
        else:
            ignore = not (band[0] <= gt["distance"][i] < band[1])
        if gt.get("zero") is not None and gt["zero"][i]:
            ignore = True
        if valid == 1 and not ignore:
            ign_gt.append(0)
        elif valid == 0 or (ignore and valid == 1):
            ign_gt.append(1)
        else:
            ign_gt.append(-1)
    for j in range(len(det["type"])):
        valid = 1 if det["type"][j].lower() in members + [det["class_name"].lower()] else -1
        if level is not None:
            outside = abs(det["bbox"][j][3] - det["bbox"][j][1]) < MIN_HEIGHT[level]
        else:
            outside = not (band[0] <= det["distance"][j] < band[1])
        ign_det.append(1 if outside else (0 if valid == 1 else -1))
    return ign_gt, ign_det


def frame_statistics(overlap, dc_overlap, ign_gt, ign_det, scores, min_overlap, compute_fp, thresh=0.0):
    """computeStatistics for one frame: ``overlap[j][i]`` detection j vs ground truth i."""
    nd, ng = len(ign_det), len(ign_gt)
    assigned = [False] * nd
    below = [compute_fp and scores[j] < thresh for j in range(nd)]
    tp = fp = fn = 0
    tp_scores = []
    for i in range(ng):
        if ign_gt[i] == -1:
            continue
        det_idx, valid_detection, max_overlap, assigned_ignored = -1, NO_DETECTION, 0.0, False
        for j in range(nd):
            if ign_det[j] == -1 or assigned[j] or below[j]:
                continue
            o = overlap[j][i]
            if not compute_fp and o > min_overlap and scores[j] > valid_detection:
                det_idx, valid_detection = j, scores[j]
            elif compute_fp and o > min_overlap and (o > max_overlap or assigned_ignored) and ign_det[j] == 0:
                max_overlap, det_idx, valid_detection, assigned_ignored = o, j, 1, False
            elif compute_fp and o > min_overlap and valid_detection == NO_DETECTION and ign_det[j] == 1:
                det_idx, valid_detection, assigned_ignored = j, 1, True
        if valid_detection == NO_DETECTION and ign_gt[i] == 0:
            fn += 1
        elif valid_detection != NO_DETECTION and (ign_gt[i] == 1 or ign_det[det_idx] == 1):
            assigned[det_idx] = True
        elif valid_detection != NO_DETECTION:
            tp += 1
            tp_scores.append(scores[det_idx])
            assigned[det_idx] = True
    if compute_fp:
        for j in range(nd):
            if not (assigned[j] or ign_det[j] == -1 or ign_det[j] == 1 or below[j]):
                fp += 1
        nstuff = 0
        for c in range(len(dc_overlap[0]) if nd else 0):
            for j in range(nd):
                if assigned[j] or ign_det[j] in (-1, 1) or below[j]:
                    continue
                if dc_overlap[j][c] > min_overlap:
                    assigned[j] = True
                    nstuff += 1
        fp -= nstuff
    return tp, fp, fn, tp_scores


def get_thresholds(scores, n_gt, n_sample=41):
    scores = sorted(scores, reverse=True)
    out, current = [], 0.0
    for i, s in enumerate(scores):
        left = (i + 1) / n_gt
        right = (i + 2) / n_gt if i < len(scores) - 1 else left
        if (right - current) < (current - left) and i < len(scores) - 1:
            continue
        out.append(s)
        current += 1.0 / (n_sample - 1.0)
    return out


def reference_ap(frames, min_overlap, op_threshold):
    """``frames``: list of (overlap, dc_overlap, ign_gt, ign_det, scores). Returns (R40, R11, (tp, fp, fn))."""
    n_gt = sum(sum(1 for g in f[2] if g == 0) for f in frames)
    scores = []
    for ov, dc, ig, idt, sc in frames:
        scores += frame_statistics(ov, dc, ig, idt, sc, min_overlap, False)[3]
    thresholds = get_thresholds(scores, n_gt) if n_gt else []
    pr = [[0, 0, 0] for _ in thresholds + [op_threshold]]
    for ov, dc, ig, idt, sc in frames:
        for t, thr in enumerate(thresholds + [op_threshold]):
            tp, fp, fn, _ = frame_statistics(ov, dc, ig, idt, sc, min_overlap, True, thr)
            pr[t][0] += tp
            pr[t][1] += fp
            pr[t][2] += fn
    precision = [0.0] * 41
    for t in range(len(thresholds)):
        tp, fp, _ = pr[t]
        precision[t] = tp / (tp + fp) if tp + fp else 0.0
    for t in range(len(thresholds)):
        precision[t] = max(precision[t:])
    r40 = sum(precision[1:]) / 40 * 100
    r11 = sum(precision[0::4]) / 11 * 100
    return (r40 if n_gt else np.nan), (r11 if n_gt else np.nan), tuple(pr[-1])
