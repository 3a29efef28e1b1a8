"""Per-stage timing of the scene and the sensors (no SUMO): posing, the four cameras, the LiDAR.

Vehicles come from :func:`roadside.scene.preview.queued_traffic` (seeded, standing in SUMO's
lanes), so the sensors are timed on their own. Prints a table, then a JSON object as the last line::

    {"frames": N, "vehicles": V, "sensor_fps": ..., "stages_ms": {...}, "cpu_ms": {...},
     "main_thread_cpu_ms": {...}, "setup_ms": {...}, "load_average": ...}

``stages_ms`` are medians of wall-clock milliseconds per frame. ``cpu_ms`` is the process CPU time of
the same stage (all threads: llvmpipe rasterises on worker threads, open3d casts on several), and
``main_thread_cpu_ms`` the Python thread's share. On a machine shared with other jobs wall time also
counts waiting for a core; compare CPU times across runs, and read ``load_average``.

    python benchmarks/bench_sensors.py [--frames 30] [--vehicles 25] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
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
        self.main: dict[str, list[float]] = defaultdict(list)

    def __call__(self, name: str, fn, *args):
        w, c, m = time.perf_counter(), time.process_time(), time.thread_time()
        out = fn(*args)
        self.wall[name].append((time.perf_counter() - w) * 1000)
        self.cpu[name].append((time.process_time() - c) * 1000)
        self.main[name].append((time.thread_time() - m) * 1000)
        return out

    @staticmethod
    def median(d: dict[str, list[float]]) -> dict[str, float]:
        return {k: round(float(np.median(v)), 2) for k, v in d.items()}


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
    cams.render(frames[0])  # warm-up: shader compile, first uploads, per-model LiDAR scenes
    for states in frames:
        lidar.cast(states)

    t = Timer()
    wall0 = time.perf_counter()
    for states in frames:
        posed = t("pose_vehicles", pose_vehicles, states)
        t("cameras", cams.render, posed, states.boxes)  # upload + 4 views + read-back + depth
        hits = t("lidar_cast", lidar.cast, states)  # per-model scenes, candidate rays only
        t("lidar_model", lidar.measure, hits, rng)
    total_s = time.perf_counter() - wall0

    # what the camera stage is made of, and each camera drawn and read back on its own
    for states in frames:
        posed = pose_vehicles(states)
        t("cameras_with_instance_masks", cams.render_frame, posed, states.boxes)
        t("camera_upload", cams.set_vehicles, posed, states.boxes)
        _, zbuf = t("camera_draw_readback", cams._draw, list(range(rig.num_cameras)), cams._flags)
        t("camera_depth_to_metres", cams._linear_depth, zbuf)
    for states in frames[: max(3, args.frames // 3)]:
        cams.set_vehicles(states)
        for k in range(rig.num_cameras):
            t(f"camera_{k}_alone", cams.render_view, k)
    static = cams.static_triangles
    cams.close()

    med, cpu, main_cpu = t.median(t.wall), t.median(t.cpu), t.median(t.main)
    n_veh = int(np.median([len(f) for f in frames]))
    print(f"world: {world.num_triangles} triangles ({static} drawn per camera); {n_veh} vehicles per frame; "
          f"{args.frames} frames; load average {os.getloadavg()[0]:.2f}")
    for k in med:
        print(f"  {k:24s} {med[k]:8.2f} ms wall {cpu[k]:8.2f} ms cpu {main_cpu[k]:8.2f} ms main thread")
    lidar_ms = round(med["lidar_cast"] + med["lidar_model"], 2)
    print(f"  cameras {med['cameras']:.1f} ms, lidar {lidar_ms:.1f} ms: sensors {args.frames / total_s:.1f} frames/s")
    print(json.dumps({
        "frames": args.frames, "vehicles": n_veh, "world_triangles": world.num_triangles,
        "static_triangles_per_camera": static,
        "sensor_fps": round(args.frames / total_s, 2),
        "stages_ms": {**med, "lidar_total": lidar_ms},
        "cpu_ms": cpu, "main_thread_cpu_ms": main_cpu,
        "setup_ms": {k: round(v[0], 1) for k, v in setup.wall.items()},
        "load_average": round(os.getloadavg()[0], 2),
    }))


if __name__ == "__main__":
    main()
