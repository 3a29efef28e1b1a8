"""Complete simulated frames per second: SUMO step + 4 images + 1 sweep + labels + files written.

Two measurements:

1. **stages**: one scenario of the profile in this process, frame by frame, timing each stage
   (SUMO stepping, scene update, the four cameras, the LiDAR, surface samples, labels, writing):
   median and p95 over ``--frames`` frames.
2. **throughput**: ``roadside.dataset.simulate.simulate`` end to end with ``--workers`` scenario processes,
   the way a dataset is really recorded, ``--throughput-frames`` frames spread over the profile's
   scenarios. A thread watches the frames' meta files appear (a frame is complete when its meta file
   exists), so the start-up (spawning the workers, imports, building the world, SUMO's warm-up) is
   reported apart from the steady rate: ``sim_fps`` counts every second from the call to its return,
   ``sim_fps_steady`` the frames after the first over the time from the first to the last.

Prints a table, then a JSON object as the last line::

    {"sim_fps": ..., "sim_fps_steady": ..., "sim_fps_per_process": ..., "stages_ms": {...}, ...}

    python benchmarks/bench_sim.py [--profile cpu] [--frames 100] [--throughput-frames 240] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import threading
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


def stage_timings(profile, frames: int, seed: int, out: Path) -> tuple[dict[str, list[float]], float, int]:
    """ms per stage of each of ``frames`` frames of scenario 0, one process; the set-up ms and the median
    vehicle count."""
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
    return dict(times), setup_ms, int(np.median(counts))


def watched_simulate(profile, out: Path, frames: int, seed: int, workers: int) -> tuple[float, list[float]]:
    """``simulate`` into ``out``: its wall time in s, and when (s after the call) each frame's meta file appeared."""
    meta, seen, stamps, done = out / "training" / "meta", set(), [], threading.Event()

    def watch() -> None:
        while not done.is_set():
            if meta.is_dir():
                for name in os.listdir(meta):
                    if name.endswith(".json") and name not in seen:
                        seen.add(name)
                        stamps.append(time.perf_counter() - t)
            time.sleep(0.02)

    t = time.perf_counter()
    watcher = threading.Thread(target=watch, name="watch-frames", daemon=True)
    watcher.start()
    try:
        simulate(profile, out, frames=frames, seed=seed, workers=workers, progress=False)
        wall = time.perf_counter() - t
    finally:
        done.set()
        watcher.join()
    return wall, sorted(stamps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", default="cpu")
    parser.add_argument("--frames", type=int, default=100, help="frames timed stage by stage, one process")
    parser.add_argument("--throughput-frames", type=int, default=240,
                        help="frames simulate() records with --workers (spread over the profile's scenarios)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for name in ("frames", "throughput_frames", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}")
    profile = load_profile(args.profile)

    with tempfile.TemporaryDirectory() as tmp:
        times, setup_ms, vehicles = stage_timings(profile, args.frames, args.seed, Path(tmp) / "stages")
        wall, stamps = watched_simulate(profile, Path(tmp) / "throughput", args.throughput_frames, args.seed,
                                        args.workers)

    median = {k: float(np.median(v)) for k, v in times.items()}
    p95 = {k: float(np.percentile(v, 95)) for k, v in times.items()}
    print(f"{'stage':<18}{'median ms':>12}{'p95 ms':>10}")
    for name in times:
        print(f"{name:<18}{median[name]:>12.1f}{p95[name]:>10.1f}")
    per_process = 1000 / median["total"]
    steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 and stamps[-1] > stamps[0] else 0.0
    print(f"one process: {per_process:.1f} frames/s steady state (setup {setup_ms / 1000:.1f} s); "
          f"simulate() with {args.workers} workers: {args.throughput_frames} frames in {wall:.1f} s, the first "
          f"after {stamps[0]:.1f} s, then {steady:.1f} frames/s")
    print(json.dumps({
        "sim_fps": round(args.throughput_frames / wall, 2),
        "sim_fps_steady": round(steady, 2),
        "first_frame_s": round(stamps[0], 2) if stamps else None,
        "sim_fps_per_process": round(per_process, 2),
        "stages_ms": {k: round(v, 2) for k, v in median.items()},
        "stages_p95_ms": {k: round(v, 2) for k, v in p95.items()},
        "frames": args.frames, "throughput_frames": args.throughput_frames, "workers": args.workers,
        "vehicles_median": vehicles, "setup_s": round(setup_ms / 1000, 2), "wall_s": round(wall, 2),
        "profile": args.profile, "load_average": round(os.getloadavg()[0], 2),
    }))


if __name__ == "__main__":
    main()
