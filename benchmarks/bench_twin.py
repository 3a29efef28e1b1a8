"""Benchmark of the near-real-time twin: four images and one sweep in, twin state out, per frame.

Runs :class:`roadside.online.OnlineTwin` over consecutive recorded frames of a dataset split and
reports the median time per update and per stage (``detect2d``, ``detect3d``, ``fusion``).
Reading the frame from disk is not timed: the loop starts with the images and the sweep in memory,
as a live rig delivers them.

Detectors. By default the profile's trained detectors run (YOLOv5 on the four images as one
batch, PointPillars ``roadside360`` on the sweep), reached through :mod:`roadside.pipeline`, which
returns the cached runs (and trains them first when a profile has none yet). To time the loop and
the fusion alone, the detector stages can **replay** detections instead:

* ``--pred PRED`` replays recorded predictions (``PRED/label_K/ID.txt``, ``PRED/label_velo/ID.txt``,
  or ``--lidar-pred`` for the LiDAR's folder);
* ``--pseudo`` replays GT-derived pseudo-detections (:mod:`roadside.twin.synthetic`).

The JSON says which (``detectors``). Data: ``--data DIR``, else the profile's simulated dataset
(``ensure_dataset``), or ``--synthetic`` for a synthetic dataset written to ``build/`` (timing only).
Target: ``update_ms`` <= 100 (a 10 Hz twin) on the 2-core machine, with the detectors included.

    .venv/bin/python benchmarks/bench_twin.py --profile smoke --synthetic

The last line printed is a JSON object with ``update_ms`` (median per frame) and ``stages_ms``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from roadside.config import load_profile
from roadside.detections.frames import read_frame_detections
from roadside.fusion.sensors import SensorGeometry
from roadside.kitti.dataset import KittiDataset
from roadside.online import OnlineTwin, ReplayDetectors
from roadside.paths import BUILD_DIR


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", default="cpu")
    ap.add_argument("--data", default=None, help="dataset folder (default: the profile's simulated dataset)")
    ap.add_argument("--synthetic", action="store_true", help="use a synthetic dataset (roadside.twin.synthetic)")
    ap.add_argument("--pred", default=None, help="recorded predictions to replay (label_K/, label_velo/)")
    ap.add_argument("--lidar-pred", default=None, help="folder of the LiDAR's label_velo/ (default: --pred)")
    ap.add_argument("--pseudo", action="store_true", help="replay GT-derived pseudo-detections (no networks)")
    ap.add_argument("--split", default="test")
    ap.add_argument("--frames", type=int, default=100, help="at most this many frames")
    ap.add_argument("--warmup", type=int, default=2, help="updates not counted")
    ap.add_argument("--parallel", action="store_true", help="run the two detector stages in two threads")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    profile = load_profile(args.profile)
    if args.synthetic:
        from roadside.twin.synthetic import write_synthetic_dataset

        root = BUILD_DIR / "bench_twin_synthetic"
        if not (root / "manifest.json").is_file():
            write_synthetic_dataset(root, frames_per_scenario=40, scenarios=1, seed=args.seed, rig=profile.rig)
        data = root
    elif args.data:
        data = Path(args.data)
    else:
        from roadside.dataset.ensure import ensure_dataset

        data = ensure_dataset(profile)
    ds = KittiDataset(data)
    ids = ds.frame_ids(args.split)[: args.frames]
    if len(ids) <= args.warmup:
        print(f"error: {data} split {args.split} has {len(ids)} frames; need more than --warmup {args.warmup}",
              file=sys.stderr)
        return 2
    calibs = [ds.calib(f) for f in ids]
    geometry = SensorGeometry.of(calibs[0], profile.rig)
    if args.pred or args.pseudo:
        if args.pred:
            dets = read_frame_detections(args.pred, ids, [c.Tr_velo_to_cam for c in calibs], profile.rig.num_cameras,
                                         lidar_root=args.lidar_pred)
            detectors = f"recorded predictions replayed from {args.pred}: the detector stages time no network"
        else:
            from roadside.twin.synthetic import pseudo_detections

            rng = np.random.default_rng(args.seed)
            dets = [pseudo_detections(ds, f, rng) for f in ids]
            detectors = "GT-derived pseudo-detections replayed: the detector stages time no network"
        replay = ReplayDetectors(dets)
        detect_2d, detect_3d = replay.detect_2d, replay.detect_3d
    else:
        from roadside.detect2d.predict import Detector
        from roadside.detect3d.predict import PillarsDetector
        from roadside.online import eq8_detector
        from roadside.pipeline import FUSION_LIDAR_VARIANT, camera_run, lidar_run

        camera = Detector.from_weights(camera_run(profile, data).weights, profile.detect2d.infer)
        detect_2d = eq8_detector(camera, camera.names)
        lidar = lidar_run(profile, data)
        detect_3d = PillarsDetector.from_checkpoint(lidar.model_path, profile.detect3d.infer)
        detectors = (f"trained: {profile.detect2d.model} ({profile.detect2d.infer.precision}, imgsz "
                     f"{profile.detect2d.infer.imgsz}, 4 cameras batched) + PointPillars {FUSION_LIDAR_VARIANT}")
    twin = OnlineTwin(detect_2d, detect_3d, geometry, profile.fusion, parallel=args.parallel)
    objects = []
    with twin:
        for f in ids:
            images = [ds.image(f, k) for k in range(profile.rig.num_cameras)]
            points = ds.points(f)
            meta = ds.meta(f)
            objects.append(len(twin.update(images, points, f, meta.time_s)))
    ms = twin.stage_ms(skip=args.warmup)
    totals = [t["total"] for t in twin.timings[args.warmup:]]
    result = {
        "update_ms": round(ms["total"], 3),
        "stages_ms": {k: round(ms[k], 3) for k in ("detect2d", "detect3d", "fusion")},
        "p90_update_ms": round(float(np.percentile(totals, 90)), 3),
        "frames": len(totals),
        "objects_per_frame": float(np.mean(objects)),
        "detectors": detectors,
        "data": str(data),
        "split": args.split,
        "parallel": args.parallel,
        "target_ms": 100,
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
