"""Speed of the tracker on this CPU: milliseconds per frame for ~40 objects (the budget is 5 ms).

    python benchmarks/bench_track.py [--profile cpu] [--states FILE] [--vehicles 40] [--frames 100] [--seed 0]

Tracks either a twin-state file (``--states``, JSON lines of ``fuse --states``) or a synthetic 10 Hz
scene (:func:`roadside.track.synthetic.synthetic_scene`: ``--vehicles`` vehicles in platoons on the
two roads, matched within 40 m of the pole, camera-only lifts beyond with the lift's along-ray
noise, one clutter detection per frame). Each frame's :meth:`Tracker.update` is timed
(wall time, ``time.perf_counter``, and this thread's CPU time, ``time.thread_time``: on a shared
machine a wall-time p90 far above the CPU time's is preemption, not the tracker); the first 10
frames are warm-up. For the synthetic scene it also reports
the identity quality: id switches per vehicle within 40 m (LiDAR-backed) and beyond (camera-only),
and the median velocity error of confirmed tracks. The machine is shared: the load average is
reported. The last line is a JSON object with ``ms_per_frame`` ``{"median", "p90"}``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from roadside.config import load_profile
from roadside.detections.state import read_states
from roadside.fusion.sensors import SensorGeometry
from roadside.kitti.calib import calib_from_rig
from roadside.track.synthetic import synthetic_scene
from roadside.track.tracker import Tracker

WARMUP = 10


def identity(scene, outputs) -> dict:
    """Id switches (a vehicle's detection carrying another track id than its previous one), by source."""
    prev: dict[int, int] = {}
    switches = {"lidar_backed": 0, "camera_only": 0}
    detections = {"lidar_backed": 0, "camera_only": 0}
    for out, state, truth in zip(outputs, scene.states, scene.truth):
        for i, v in enumerate(truth):
            if v < 0:
                continue
            key = "camera_only" if state.sources[i] == "camera" else "lidar_backed"
            detections[key] += 1
            if v in prev and prev[v] != out.track_id[i]:
                switches[key] += 1
            prev[int(v)] = int(out.track_id[i])
    err = [np.hypot(*(o.velocity[i] - scene.velocity[v])) for o, tr in zip(outputs, scene.truth)
           for i, v in enumerate(tr) if v >= 0 and o.track_status[i] == "confirmed"]
    return {"switches_per_1000_detections": {k: round(1000 * switches[k] / max(detections[k], 1), 2) for k in switches},
            "velocity_error_mps_median": round(float(np.median(err)), 3) if err else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="cpu")
    ap.add_argument("--states", default=None, help="twin-state JSON lines to track (default: the synthetic scene)")
    ap.add_argument("--vehicles", type=int, default=40)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    profile = load_profile(args.profile)
    geometry = SensorGeometry.of(calib_from_rig(profile.rig), profile.rig)
    scene = None
    if args.states:
        states = read_states(args.states)
    else:
        scene = synthetic_scene(geometry, np.random.default_rng(args.seed), vehicles=args.vehicles, frames=args.frames,
                                config=profile.track)
        states = scene.states
    tracker = Tracker(profile.track, geometry)
    load_before = os.getloadavg()
    ms, cpu_ms, outputs = [], [], []
    for state in states:
        t0, c0 = time.perf_counter(), time.thread_time()
        outputs.append(tracker.update(state))
        ms.append((time.perf_counter() - t0) * 1000.0)
        cpu_ms.append((time.thread_time() - c0) * 1000.0)
    timed = np.array(ms[WARMUP:] if len(ms) > WARMUP else ms)
    cpu = np.array(cpu_ms[WARMUP:] if len(cpu_ms) > WARMUP else cpu_ms)
    result = {
        "input": args.states or f"synthetic {args.vehicles} vehicles, {args.frames} frames at 10 Hz, seed {args.seed}",
        "frames": len(states), "objects_per_frame": round(float(np.mean([len(s) for s in states])), 1),
        "tracks_per_frame": round(float(np.mean([len(o) for o in outputs])), 1),
        "load_average": [round(x, 2) for x in load_before + os.getloadavg()],
        **(identity(scene, outputs) if scene is not None else {}),
        "cpu_ms_per_frame": {"median": round(float(np.median(cpu)), 3), "p90": round(float(np.percentile(cpu, 90)), 3)},
        "ms_per_frame": {"median": round(float(np.median(timed)), 3), "p90": round(float(np.percentile(timed, 90)), 3)},
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
