"""Benchmark of the KITTI-protocol evaluator: 1,000 frames, 20 ground-truth and 50 predicted boxes each.

Scores the same synthetic split in 3D and in BEV with ``roadside.evaluate.evaluator.evaluate``
(distance bands + overall, IoU 0.7 and 0.5, operating point, points breakdown): the time from
in-memory label lists to the finished :class:`Evaluation`. Predictions are noisy copies of most
ground-truth boxes, duplicates near them and false positives scattered over the 100 m range,
so the polygon clipping sees realistic overlap counts.

Run on one core (the target is under 5 s each)::

    OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 taskset -c 0 \\
        .venv/bin/python benchmarks/bench_eval.py

The last line printed is a JSON object with ``seconds_3d`` and ``seconds_bev``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (thread settings first)

from roadside.evaluate.evaluator import RIG_TR_VELO_TO_CAM, evaluate  # noqa: E402
from roadside.evaluate.iou import iou_3d_pairs  # noqa: E402
from roadside.evaluate.matching import frame_pairs  # noqa: E402
from roadside.kitti.labels import KittiLabels  # noqa: E402


def _vehicles(rng: np.random.Generator, n: int) -> np.ndarray:
    r = np.sqrt(rng.uniform(4.0**2, 100.0**2, n))
    phi = rng.uniform(-np.pi, np.pi, n)
    length = rng.uniform(3.8, 12.0, n)
    width = np.clip(length * 0.35 + rng.normal(0, 0.1, n), 1.6, 2.6)
    height = rng.uniform(1.4, 3.4, n)
    return np.stack([r * np.cos(phi), r * np.sin(phi), -3.17 + height / 2, length, width, height,
                     rng.uniform(-np.pi, np.pi, n)], -1)


def synthetic_split(frames: int, n_gt: int, n_pred: int, seed: int) -> tuple[list, list, list]:
    """Ground truth, predictions and LiDAR point counts per frame (``KittiLabels``)."""
    rng = np.random.default_rng(seed)
    gt, pred, points = [], [], []
    types = np.array(["Car", "Van", "Truck", "Bus"])
    for _ in range(frames):
        g = _vehicles(rng, n_gt)
        found = g[rng.random(n_gt) < 0.85]
        jitter = np.c_[rng.normal(0, 0.15, (len(found), 3)), rng.normal(0, 0.06, (len(found), 3)),
                       rng.normal(0, 0.03, len(found))]
        hits = found + jitter
        dup_src = g[rng.integers(0, n_gt, 8)]
        dups = dup_src + np.c_[rng.normal(0, 1.2, (8, 3)), np.zeros((8, 3)), rng.normal(0, 0.3, 8)]
        fps = _vehicles(rng, max(0, n_pred - len(hits) - len(dups)))
        p = np.r_[hits, dups, fps][:n_pred]
        p[:, 3:6] = np.abs(p[:, 3:6]) + 0.1
        score = np.r_[rng.uniform(0.3, 1.0, len(hits)), rng.uniform(0.05, 0.6, len(p) - len(hits))]
        gt.append(KittiLabels.from_lidar_boxes(g, RIG_TR_VELO_TO_CAM, types[rng.integers(0, 4, n_gt)]))
        pred.append(KittiLabels.from_lidar_boxes(p, RIG_TR_VELO_TO_CAM, ["Car"] * len(p), score=score))
        points.append(np.maximum(0, (4000 / np.hypot(g[:, 0], g[:, 1]) * rng.uniform(0, 2, n_gt)).astype(int)))
    return gt, pred, points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--gt", type=int, default=20)
    parser.add_argument("--pred", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs")
    args = parser.parse_args()

    gt, pred, points = synthetic_split(args.frames, args.gt, args.pred, args.seed)
    seconds = {}
    results = {}
    for kind in ("3d", "bev"):
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            ev = evaluate(gt, pred, kind, num_points=points)
            best = min(best, time.perf_counter() - t0)
        seconds[kind] = best
        results[kind] = ev
        print(f"{kind}: {best:.3f} s  AP R40 {({k: round(v, 2) for k, v in ev.ap_r40().items()})}")

    # the polygon stage alone: every same-frame pair, circle pre-filter, exact clipping
    g = np.concatenate([x.lidar_boxes(RIG_TR_VELO_TO_CAM) for x in gt])
    p = np.concatenate([x.lidar_boxes(RIG_TR_VELO_TO_CAM) for x in pred])
    ia, ib = frame_pairs(np.full(args.frames, args.gt), np.full(args.frames, args.pred))
    t0 = time.perf_counter()
    v = iou_3d_pairs(g, p, ia, ib)
    t_iou = time.perf_counter() - t0
    print(f"iou_3d over {len(ia):,} same-frame pairs ({int(np.sum(v > 0)):,} overlapping): {t_iou:.3f} s")

    print(json.dumps({
        "frames": args.frames, "gt_per_frame": args.gt, "pred_per_frame": args.pred,
        "seconds_3d": round(seconds["3d"], 3), "seconds_bev": round(seconds["bev"], 3),
        "seconds_iou_3d_pairs": round(t_iou, 3), "pairs": int(len(ia)), "overlapping_pairs": int(np.sum(v > 0)),
        "ap_r40_3d_overall": round(results["3d"].ap_r40()["overall"], 3),
    }))


if __name__ == "__main__":
    main()
