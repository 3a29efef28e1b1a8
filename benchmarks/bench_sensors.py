"""Per-stage timing of the scene and the sensors (no SUMO): world build, posing, each camera, LiDAR.

Prints a table, then a JSON object as the last line::

    {"frames": N, "vehicles": V, "sensor_fps": ..., "stages_ms": {...}, "cpu_ms": {...}, ...}

``stages_ms`` are medians of wall-clock milliseconds per frame; ``cpu_ms`` the process CPU time of
the same stages (llvmpipe renders on worker threads, so CPU time can exceed wall time, and on a
shared machine wall time also includes waiting for the cores).

    python benchmarks/bench_sensors.py [--frames 30] [--vehicles 25] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections import defaultdict

import numpy as np

from roadside.config import RigConfig, TrafficConfig
from roadside.scene.preview import queued_traffic
from roadside.scene.vehicles import pose_vehicles
from roadside.scene.world import build_world
from roadside.sensors.camera import CameraRenderer
from roadside.sensors.lidar import Lidar
from roadside.sim.network import build_network


class Timer:
    def __init__(self) -> None:
        self.wall: dict[str, list[float]] = defaultdict(list)
        self.cpu: dict[str, list[float]] = defaultdict(list)

    def __call__(self, name: str, fn, *args):
        w, c = time.perf_counter(), time.process_time()
        out = fn(*args)
        self.wall[name].append((time.perf_counter() - w) * 1000)
        self.cpu[name].append((time.process_time() - c) * 1000)
        return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--vehicles", type=int, default=25)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    traffic, rig = TrafficConfig(), RigConfig()
    setup = Timer()
    with tempfile.TemporaryDirectory() as tmp:
        net = build_network(traffic, tmp).net
        world = setup("world_build", build_world, net, traffic, args.seed)
    cams = setup("camera_init", CameraRenderer, world, rig)
    lidar = setup("lidar_init", Lidar, world, rig)
    rng = np.random.default_rng(args.seed)
    frames = [queued_traffic(world.layout, args.vehicles, np.random.default_rng([args.seed, i]))
              for i in range(args.frames)]
    t = Timer()
    cams.render(frames[0])  # warm-up: shader compile, first uploads
    wall0 = time.perf_counter()
    for states in frames:
        posed = t("pose_vehicles", pose_vehicles, states)
        t("cameras_all", cams.render, posed, states.boxes)  # upload + 4 views + read-back + depth
        hits = t("lidar_cast", lidar.cast, states)  # per-model path (cached scenes, candidate rays)
        t("lidar_model", lidar.measure, hits, rng)
    total_s = time.perf_counter() - wall0
    # the parts of the camera stage, and each camera on its own (one view per draw and read-back)
    for states in frames[: max(3, args.frames // 3)]:
        posed = pose_vehicles(states)
        t("camera_upload", cams.set_vehicles, posed, states.boxes)
        for k in range(rig.num_cameras):
            t(f"camera_{k}_alone", cams.render_view, k)
    cams.close()

    med = {k: round(float(np.median(v)), 2) for k, v in t.wall.items()}
    cpu = {k: round(float(np.median(v)), 2) for k, v in t.cpu.items()}
    cameras = med["cameras_all"]
    lidar_ms = round(med["lidar_cast"] + med["lidar_model"], 2)
    n_veh = int(np.median([len(f) for f in frames]))
    print(f"world: {world.num_triangles} triangles; {n_veh} vehicles per frame; {args.frames} frames")
    for k in med:
        print(f"  {k:16s} {med[k]:8.2f} ms wall  {cpu[k]:8.2f} ms cpu")
    print(f"  {'cameras (4)':15s} {cameras:8.2f} ms   lidar {lidar_ms:.2f} ms   "
          f"sensors {args.frames / total_s:.1f} frames/s")
    result = {
        "frames": args.frames, "vehicles": n_veh, "world_triangles": world.num_triangles,
        "sensor_fps": round(args.frames / total_s, 2),
        "stages_ms": {**med, "lidar_total": lidar_ms},
        "cpu_ms": cpu,
        "setup_ms": {k: round(v[0], 1) for k, v in setup.wall.items()},
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
