"""Complete simulated frames per second: SUMO step + 4 images + 1 sweep + labels + files written.

Two measurements:

1. **stages**: one scenario of the profile in this process, frame by frame, timing each stage
   (SUMO stepping, scene update, the four cameras, the LiDAR, surface samples, labels, writing).
2. **throughput**: ``roadside.dataset.simulate.simulate`` end to end with ``--workers`` scenario processes,
   the way a dataset is really recorded (startup of the workers included and reported apart).

Prints a table, then a JSON object as the last line::

    {"sim_fps": ..., "sim_fps_per_process": ..., "stages_ms": {...}, "frames": N, "workers": W, ...}

    python benchmarks/bench_sim.py [--profile cpu] [--frames 40] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from roadside.config import load_profile
from roadside.dataset.record import record_frame
from roadside.dataset.simulate import simulate
from roadside.kitti.calib import calib_from_rig, format_calib, parse_calib
from roadside.sensors.suite import SensorSuite
from roadside.sim.demand import make_scenario, write_scenario
from roadside.sim.network import build_network
from roadside.sim.traffic import TrafficSimulation


def stage_timings(profile, frames: int, seed: int, out: Path) -> tuple[dict[str, float], float, int]:
    """Median ms per stage over ``frames`` frames of scenario 0, one process; and the median vehicle count."""
    net = build_network(profile.traffic, out / "sumo").net
    for sub in ["velodyne", "calib", "label_velo", "meta"] + [f"{p}_{k}" for k in range(profile.rig.num_cameras)
                                                            for p in ("image", "label")]:
        (out / "training" / sub).mkdir(parents=True, exist_ok=True)
    scenario = make_scenario(profile.dataset, seed, 0)
    ds, step = profile.dataset, profile.traffic.step_length_s
    files = write_scenario(net, scenario, profile.traffic, ds.warmup_s + (frames + 2) * ds.record_every_steps * step)
    t = time.perf_counter()
    suite = SensorSuite(profile, net, seed)
    setup_ms = 1000 * (time.perf_counter() - t)
    calib_text = format_calib(calib_from_rig(profile.rig))
    calib = parse_calib(calib_text)
    times: dict[str, list[float]] = defaultdict(list)
    counts = []
    with TrafficSimulation(files.sumocfg, scenario, step) as sim:
        sim.advance(int(round(ds.warmup_s / step)))
        for j in range(frames + 2):  # two warm-up frames, not counted
            t0 = time.perf_counter()
            sim.advance(ds.record_every_steps)
            vehicles = sim.vehicles()
            t1 = time.perf_counter()
            frame = suite.observe(vehicles, np.random.default_rng([seed, 0, j]))
            stages = record_frame(out, f"{j:06d}", 0, sim.time_s, vehicles, frame, profile, calib, calib_text)
            t2 = time.perf_counter()
            if j < 2:
                continue
            counts.append(len(vehicles))
            times["sumo"].append(1000 * (t1 - t0))
            for name, ms in {**frame.stages_ms, **stages}.items():
                times[name].append(ms)
            times["total"].append(1000 * (t2 - t0))
    suite.close()
    return {k: float(np.median(v)) for k, v in times.items()}, setup_ms, int(np.median(counts))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", default="cpu")
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    profile = load_profile(args.profile)

    with tempfile.TemporaryDirectory() as tmp:
        stages, setup_ms, vehicles = stage_timings(profile, args.frames, args.seed, Path(tmp) / "stages")
        t = time.perf_counter()
        simulate(profile, Path(tmp) / "throughput", frames=args.frames, seed=args.seed, workers=args.workers,
                 progress=False)
        wall = time.perf_counter() - t

    print(f"{'stage':<18}{'ms / frame':>12}")
    for name, ms in stages.items():
        print(f"{name:<18}{ms:>12.1f}")
    per_process = 1000 / stages["total"]
    print(f"one process: {per_process:.1f} frames/s steady state (setup {setup_ms / 1000:.1f} s); "
          f"simulate() with {args.workers} workers: {args.frames} frames in {wall:.1f} s")
    print(json.dumps({
        "sim_fps": round(args.frames / wall, 2),
        "sim_fps_per_process": round(per_process, 2),
        "stages_ms": {k: round(v, 2) for k, v in stages.items()},
        "frames": args.frames, "workers": args.workers, "vehicles_median": vehicles,
        "setup_s": round(setup_ms / 1000, 2), "wall_s": round(wall, 2), "profile": args.profile,
        "load_average": round(os.getloadavg()[0], 2),
    }))


if __name__ == "__main__":
    main()
