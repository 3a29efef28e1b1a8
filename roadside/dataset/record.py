"""Record one scenario: SUMO steps, the sensor suite observes, the ground truth is cut and a frame's files written (meta last)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from roadside.atomic import write_text_atomic
from roadside.config import Profile
from roadside.config.conditions import CLEAR, Condition
from roadside.dataset.pool import tick
from roadside.groundtruth import (
    camera_labels,
    camera_truth,
    in_lidar_range,
    lidar_points_per_vehicle,
    velo_labels,
)
from roadside.kitti.calib import Calib, calib_from_rig, format_calib, parse_calib
from roadside.kitti.labels import format_labels
from roadside.kitti.meta import FrameMeta
from roadside.kitti.png import write_png
from roadside.kitti.velodyne import write_points
from roadside.sensors.conditions import apply_condition, condition_rng
from roadside.sensors.suite import sensor_suite
from roadside.sim.demand import make_scenario, write_scenario
from roadside.sim.outputs import PARTIAL_PREFIX, SumoOutputs, finish_outputs
from roadside.sim.traffic import TrafficSimulation, sumo_output_time


@dataclass(frozen=True)
class ScenarioTask:
    """Frames ``first_id .. first_id + frames - 1`` of one scenario.

    The last three fields are for sequences (:mod:`roadside.dataset.sequences`); left at their defaults,
    the frame dataset's values apply: ``warmup_s`` (simulated time before the first frame) and
    ``every_steps`` (SUMO steps between frames) from ``profile.dataset``, and SUMO writes no outputs.
    With ``sumo_outputs`` SUMO writes its measurements (:mod:`roadside.sim.outputs`) into
    ``sumo/outputs/<scenario>/``, on the grid of the frames. With ``outputs`` each frame is observed
    once and written to each ``(condition, folder)``: the condition applied to what the sensors recorded
    (:mod:`roadside.sensors.conditions`), the ground truth cut from the clear frame, the condition named
    in the frame's meta (``out_dir`` then holds SUMO's scenario files; pass the first folder).
    """

    profile: Profile
    out_dir: Path
    seed: int
    scenario_index: int
    first_id: int
    frames: int
    warmup_s: float | None = None
    every_steps: int | None = None
    sumo_outputs: bool = False
    outputs: tuple[tuple[Condition, Path], ...] = ()

    def targets(self, frame: int) -> tuple[tuple[Condition, Path], ...]:
        """The ``(condition, folder)`` pairs frame ``frame`` (0-based, within the task) is written to:
        ``outputs``; else ``out_dir`` under the profile's weather mix (``conditions.train_mix``: condition
        ``(scenario_index + frame) % len(mix)``) or in clear weather."""
        if self.outputs:
            return self.outputs
        mix = self.profile.conditions.mix
        return ((mix[(self.scenario_index + frame) % len(mix)] if mix else CLEAR, self.out_dir),)


def frame_id(index: int) -> str:
    """KITTI's six-digit frame id."""
    return f"{index:06d}"


def frame_paths(out_dir: Path, fid: str, num_cameras: int) -> dict[str, Path]:
    """Every file of one frame, keyed by folder name; ``meta`` is last (it marks completion)."""
    t = out_dir / "training"
    paths = {"velodyne": t / "velodyne" / f"{fid}.bin", "calib": t / "calib" / f"{fid}.txt"}
    for k in range(num_cameras):
        paths[f"image_{k}"] = t / f"image_{k}" / f"{fid}.png"
        paths[f"label_{k}"] = t / f"label_{k}" / f"{fid}.txt"
    paths["label_velo"] = t / "label_velo" / f"{fid}.txt"
    paths["meta"] = t / "meta" / f"{fid}.json"
    return paths


def frame_complete(out_dir: Path, fid: str, num_cameras: int) -> bool:
    return all(p.is_file() for p in frame_paths(out_dir, fid, num_cameras).values())


def record_frame(out_dir: Path, fid: str, scenario_index: int, time_s: float, vehicles, frame, profile: Profile,
                 calib: Calib, calib_text: str, condition: Condition = CLEAR, sensed=None,
                 condition_info: dict | None = None) -> dict[str, float]:
    """Cut the ground truth of one observed frame and write all its files (meta last).

    Args:
        vehicles: the frame's ``VehicleStates``; ``frame`` the ``SensorFrame`` the suite observed.
        condition, sensed, condition_info: the frame's condition, the sensors' data under it (a
            ``SensorFrame``; None: ``frame``'s) and what its models did (stored in the meta). The labels
            and ``num_lidar_points`` always come from the clear ``frame``.

    Returns the wall time in ms of the ``labels`` and ``writing`` stages.
    """

    t0 = time.perf_counter()
    rig = profile.rig
    truths = camera_truth(vehicles, frame.sample_points, frame.sample_normals, rig, calib, frame.instance,
                          profile.labels)
    velo_rows = np.flatnonzero(in_lidar_range(vehicles, rig))
    npts = lidar_points_per_vehicle(frame.point_instance, len(vehicles))
    position = np.full(len(vehicles), -1, dtype=np.int64)
    position[velo_rows] = np.arange(len(velo_rows))
    cam_text = [format_labels(camera_labels(vehicles, t, rig, calib, k)) for k, t in enumerate(truths)]
    velo_text = format_labels(velo_labels(vehicles, velo_rows, rig, calib))
    centres = vehicles.boxes[velo_rows, :2] - np.asarray(rig.pole_xy_m)
    meta = FrameMeta(
        frame_id=fid, scenario=scenario_index, time_s=time_s,
        track_id=vehicles.track_id[velo_rows], vtype=vehicles.vtype[velo_rows],
        num_lidar_points=npts[velo_rows], distance_m=np.hypot(centres[:, 0], centres[:, 1]),
        camera_track_id=tuple(vehicles.track_id[t.rows] for t in truths),
        camera_rows=tuple(position[t.rows] for t in truths),
        camera_visible=tuple(t.visible_fraction for t in truths),
        condition=None if condition == CLEAR else {"name": condition.name, **(condition_info or {})},
    )
    t1 = time.perf_counter()
    paths = frame_paths(out_dir, fid, rig.num_cameras)
    out = frame if sensed is None else sensed
    write_points(paths["velodyne"], out.points)
    write_text_atomic(paths["calib"], calib_text)
    for k in range(rig.num_cameras):
        write_png(paths[f"image_{k}"], out.rgb[k])
        write_text_atomic(paths[f"label_{k}"], cam_text[k])
    write_text_atomic(paths["label_velo"], velo_text)
    write_text_atomic(paths["meta"], meta.to_json())  # last: the frame is complete
    t2 = time.perf_counter()
    return {"labels": 1000 * (t1 - t0), "writing": 1000 * (t2 - t1)}


def record_scenario(task: ScenarioTask) -> list[str]:
    """Worker: run one scenario's SUMO simulation and write its missing frames. Returns the frame ids.

    Each frame, done or found done, ticks the queue of the pool it runs in (:func:`roadside.dataset.pool.tick`).
    """

    profile, out_dir = task.profile, task.out_dir
    rig, ds = profile.rig, profile.dataset
    scenario = make_scenario(ds, task.seed, task.scenario_index, profile.road_users)
    net = out_dir / "sumo" / "intersection.net.xml"
    step_s = profile.traffic.step_length_s
    warmup_s = ds.warmup_s if task.warmup_s is None else task.warmup_s
    every = ds.record_every_steps if task.every_steps is None else task.every_steps
    warmup_steps = int(round(warmup_s / step_s))
    end_s = warmup_s + (task.frames + 1) * every * step_s
    outputs, options = None, ()
    if task.sumo_outputs:
        outputs = SumoOutputs(Path("outputs") / scenario.name,
                              begin_s=sumo_output_time(warmup_steps * step_s, step_s), period_s=every * step_s)
        options = ("--output-prefix", PARTIAL_PREFIX)
    files = write_scenario(net, scenario, profile.traffic, end_s, outputs)
    calib_text = format_calib(calib_from_rig(rig))
    calib = parse_calib(calib_text)  # the labels are cut with the calibration exactly as the files hold it
    ids = [frame_id(task.first_id + j) for j in range(task.frames)]
    suite = None
    with TrafficSimulation(files.sumocfg, scenario, step_s, options) as sim:
        sim.advance(warmup_steps)
        for j, fid in enumerate(ids):
            if j:
                sim.advance(every)
            todo = [(c, d) for c, d in task.targets(j) if not frame_complete(d, fid, rig.num_cameras)]
            if todo:
                if suite is None:
                    suite = sensor_suite(profile, net, task.seed)
                vehicles = sim.vehicles()
                frame = suite.observe(vehicles, np.random.default_rng([task.seed, task.scenario_index, j]))
                for condition, folder in todo:
                    sensed, info = None, None
                    if condition != CLEAR:
                        lit = vehicles.boxes[~vehicles.road_user_mask()]  # head and tail lights: motor vehicles
                        sensed, info = apply_condition(frame, lit, condition, profile.conditions, rig,
                                                       suite.lamps_world,
                                                       condition_rng(task.seed, task.scenario_index, j, condition))
                    record_frame(folder, fid, task.scenario_index, sim.time_s, vehicles, frame, profile, calib,
                                 calib_text, condition, sensed, info)
            tick()
    if outputs is not None:  # SUMO has closed its files: give them their final names
        finish_outputs(net.parent / outputs.folder)
    return ids
