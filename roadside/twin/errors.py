"""Where the twin's errors come from: each miss and each false track of a tracked system, by cause and band.

The tracking goals are scored by :mod:`roadside.twin.tracking`; this module says *why* a score is
what it is, frame by frame, with the same 2 m centre rule and the fusion gain's counting rule (a
vehicle no sensor saw is ignored, an output on it is not scored). In each frame the twin's outputs
(its confirmed and coasting tracks) and, separately, the system's untracked detections are
matched one-to-one to the ground truth by ``scipy.optimize.linear_sum_assignment`` on centre
distance within ``radius_m`` (an optimal matching, where :func:`roadside.evaluate.tracking.frame_f1`
is greedy: the totals can differ from its counts by a few in a thousand; the causes are the point
here, the scores are there). Every counted vehicle then falls into one of

* ``found``: a twin track holds it;
* ``missed_undetected``: no detection of the system within ``radius_m`` either; the tracker had
  nothing to work with (out of the detector's field, hidden, or a lift too far off);
* ``missed_by_tracker``: a detection found it but the twin did not (a tentative track not yet
  confirmed, or a filtered position pulled more than ``radius_m`` away);

and every twin output that finds no vehicle is a false track, ``false_confirmed`` (updated by a
detection in this frame: the detector's own false alarm, confirmed) or ``false_coasting`` (a
prediction without a detection: drift or a vehicle that left). Misses are binned by the
vehicle's distance from the pole, false tracks by their own; outputs at or beyond the last band
are not scored (the gain's rule).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from roadside.detections.state import TWIN_STATUSES, TwinState
from roadside.twin.gain import SYSTEMS
from roadside.twin.tracking import TrackingReport
from roadside.twin.truth import FrameTruth

#: The causes, in the order of the table's columns and the figure's stacks.
CAUSES = ("found", "missed_undetected", "missed_by_tracker", "false_confirmed", "false_coasting")


def centre_matches(gt_xy: np.ndarray, xy: np.ndarray, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Optimal one-to-one pairs ``(gt_rows, out_rows)`` of ``(G, 2)`` and ``(N, 2)`` centres (metres) within
    ``radius_m`` (``scipy.optimize.linear_sum_assignment`` on centre distance)."""
    if not len(gt_xy) or not len(xy):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    d = np.hypot(gt_xy[:, None, 0] - xy[None, :, 0], gt_xy[:, None, 1] - xy[None, :, 1])
    r, c = linear_sum_assignment(np.where(d <= radius_m, d, 1e6))
    ok = d[r, c] <= radius_m
    return r[ok], c[ok]


def _band(distance_m: np.ndarray, edges: Sequence[tuple[float, float]]) -> np.ndarray:
    """``(N,)`` index of the band of each distance, -1 outside every band."""
    out = np.full(len(distance_m), -1, np.int64)
    for k, (lo, hi) in enumerate(edges):
        out[(distance_m >= lo) & (distance_m < hi)] = k
    return out


def twin_errors(tracked: Sequence[TwinState], untracked: Sequence[TwinState], truths: Sequence[FrameTruth],
                pole_xy: tuple[float, float], band_edges: Sequence[tuple[float, float]],
                radius_m: float = 2.0) -> np.ndarray:
    """``(B, len(CAUSES))`` int counts of each cause (module docstring) per distance band.

    Args:
        tracked: the tracker's outputs, frame by frame; untracked: the same frames' detections.
        truths: the ground truth of the same frames.
        pole_xy: the pole's world ``(x, y)`` (m); band_edges: ``(lo, hi)`` metres from it.
        radius_m: the centre-distance rule (m).
    """
    if not (len(tracked) == len(untracked) == len(truths)):
        raise ValueError(f"{len(tracked)} tracked frames, {len(untracked)} untracked, {len(truths)} of ground truth")
    counts = np.zeros((len(band_edges), len(CAUSES)), np.int64)
    pole = np.asarray(pole_xy, dtype=np.float64)
    for out, det, truth in zip(tracked, untracked, truths):
        gt = np.asarray(truth.boxes, dtype=np.float64).reshape(-1, 7)[:, :2]
        counted = np.asarray(truth.counted, dtype=bool)
        twin = np.isin(out.track_status, TWIN_STATUSES)
        txy, status = out.boxes[twin, :2], out.track_status[twin]
        g_t, o_t = centre_matches(gt, txy, radius_m)
        g_d, _ = centre_matches(gt, det.boxes[:, :2], radius_m)
        found = np.zeros(len(gt), bool)
        found[g_t] = True
        detected = np.zeros(len(gt), bool)
        detected[g_d] = True
        gband = _band(np.hypot(*(gt - pole).T) if len(gt) else np.zeros(0), band_edges)
        for col, sel in ((0, found), (1, ~found & ~detected), (2, ~found & detected)):
            np.add.at(counts[:, col], gband[counted & sel & (gband >= 0)], 1)
        free = np.ones(len(txy), bool)
        free[o_t] = False  # matched to a vehicle: counted ones are found, ignored ones are not scored
        tband = _band(np.hypot(*(txy - pole).T) if len(txy) else np.zeros(0), band_edges)
        for col, name in ((3, "confirmed"), (4, "coasting")):
            np.add.at(counts[:, col], tband[free & (status == name) & (tband >= 0)], 1)
    return counts


def error_rows(counts: np.ndarray, band_edges: Sequence[tuple[float, float]], system: str) -> list[dict]:
    """One table row per band (``0-30m`` ...) and ``all``: the counts of each cause, ``recall`` and
    ``precision`` (percent) of the twin under this matching."""
    names = [f"{lo:g}-{hi:g}m" for lo, hi in band_edges] + ["all"]
    rows = []
    for name, c in zip(names, [*counts, counts.sum(axis=0)]):
        n_gt = c[0] + c[1] + c[2]
        n_out = c[0] + c[3] + c[4]
        rows.append({"system": system, "band": name, **{k: int(v) for k, v in zip(CAUSES, c)},
                     "recall": 100.0 * c[0] / n_gt if n_gt else float("nan"),
                     "precision": 100.0 * c[0] / n_out if n_out else float("nan")})
    return rows


def tracking_error_rows(report: TrackingReport, pole_xy: tuple[float, float],
                        band_edges: Sequence[tuple[float, float]], radius_m: float = 2.0) -> list[dict]:
    """:func:`error_rows` of every system of a :class:`~roadside.twin.tracking.TrackingReport`
    (its tracked and untracked states of every sequence)."""
    truths = [t for seq in report.truths for t in seq]
    rows = []
    for system in SYSTEMS:
        tracked = [s for seq in report.states[system] for s in seq]
        untracked = [s for seq in report.untracked[system] for s in seq]
        rows += error_rows(twin_errors(tracked, untracked, truths, pole_xy, band_edges, radius_m), band_edges, system)
    return rows
