"""Record a simulated KITTI dataset: atomic, resumable, deterministic, one process per scenario.

``simulate(profile, out_dir, frames, seed)`` writes::

    DIR/manifest.json                     config, seed, package versions, sha256 of every file
    DIR/ImageSets/{train,val,test}.txt    frame ids; a split is a set of whole scenarios
    DIR/training/velodyne/ID.bin          float32 x y z intensity, lidar frame
    DIR/training/image_K/ID.png           camera K, RGB
    DIR/training/calib/ID.txt             P0..P3, R0_rect, Tr_velo_to_cam, Tr_imu_to_velo
    DIR/training/label_K/ID.txt           objects camera K sees (2D box in image_K)
    DIR/training/label_velo/ID.txt        every object within LiDAR range (2D box zero)
    DIR/training/meta/ID.json             per object: track id, vType, LiDAR points, distance
    DIR/sumo/                             the network, routes and signal programs (open in sumo-gui)

Every file is written through a temporary file and a rename; a frame's meta file is written
last, so a frame is complete exactly when its meta file exists. A run that is interrupted and
started again replays each scenario's SUMO run (cheap) and renders only the missing frames. The
random numbers of frame ``j`` of scenario ``i`` come from ``default_rng([seed, i, j])``, so a
resumed run writes the same bytes as an uninterrupted one.
"""

from __future__ import annotations

import importlib.metadata
import json
import multiprocessing
import os
import platform
import queue
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from roadside import __version__
from roadside.atomic import write_text_atomic, write_with
from roadside.config import Profile, to_dict
from roadside.digest import file_sha256
from roadside.kitti.calib import calib_from_rig, format_calib
from roadside.kitti.dataset import SPLITS
from roadside.kitti.labels import format_labels
from roadside.kitti.meta import FrameMeta
from roadside.kitti.velodyne import write_points

#: Bumped whenever the code that makes the data changes what it writes (scene, sensors, ground truth):
#: it is part of the run record and of the dataset folder's fingerprint, so old data is never reused.
DATASET_VERSION = 2

PACKAGES = ("numpy", "trimesh", "pyrender", "PyOpenGL", "open3d", "eclipse-sumo", "libsumo", "pillow")


class ExportError(RuntimeError):
    """The dataset cannot be written where or as asked."""


@dataclass(frozen=True)
class ScenarioTask:
    """Frames ``first_id .. first_id + frames - 1`` of one scenario."""

    profile: Profile
    out_dir: Path
    seed: int
    scenario_index: int
    first_id: int
    frames: int


def frame_id(index: int) -> str:
    """KITTI's six-digit frame id."""
    return f"{index:06d}"


def frames_per_scenario(frames: int, num_scenarios: int) -> list[int]:
    """Spread ``frames`` over the scenarios as evenly as possible (earlier scenarios take the remainder)."""
    base, extra = divmod(frames, num_scenarios)
    return [base + (1 if i < extra else 0) for i in range(num_scenarios)]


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


def _check_writable(out_dir: Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / f".write-test-{os.getpid()}"
        probe.write_text("ok")
        probe.unlink()
    except OSError as err:
        raise ExportError(f"{out_dir}: cannot write the dataset there ({err.strerror or err})") from None


#: The profile sections a dataset's bytes depend on (detectors, evaluation and fusion settings do not).
DATA_SECTIONS = ("rig", "traffic", "dataset", "labels")


def _run_record(profile: Profile, seed: int, frames: int) -> dict:
    return {"dataset_version": DATASET_VERSION, "profile": to_dict(profile), "seed": seed, "frames": frames}


def same_data(stored: dict, record: dict) -> bool:
    """Whether two run records describe the same data: version, seed, frames and the profile's
    :data:`DATA_SECTIONS` agree (a change of the detector, evaluation or fusion sections of a profile
    must not re-simulate, nor make the folder look like another dataset).

    >>> a = {"dataset_version": 2, "seed": 0, "frames": 4, "profile": {"rig": 1, "traffic": 2, "dataset": 3,
    ...      "labels": 4, "detect2d": {"epochs": 3}}}
    >>> same_data(a, {**a, "profile": {**a["profile"], "detect2d": {"epochs": 9}, "fusion": {}}})
    True
    >>> same_data(a, {**a, "profile": {**a["profile"], "rig": 5}}), same_data(a, {**a, "seed": 1})
    (False, False)
    """
    if any(stored.get(k) != record.get(k) for k in ("dataset_version", "seed", "frames")):
        return False
    sp, rp = stored.get("profile") or {}, record.get("profile") or {}
    return all(sp.get(k) == rp.get(k) for k in DATA_SECTIONS)


def _claim(out_dir: Path, record: dict) -> None:
    """Refuse to mix two datasets in one folder; remember what this folder is being filled with."""
    path = out_dir / ".run.json"
    if path.is_file():
        previous = json.loads(path.read_text())
        if not same_data(previous, record):
            raise ExportError(
                f"{out_dir} holds a dataset of another configuration (seed {previous.get('seed')}, "
                f"{previous.get('frames')} frames, profile {previous.get('profile', {}).get('name')}): "
                "choose another folder or delete this one")
        return
    if (out_dir / "training").exists():
        raise ExportError(f"{out_dir}: has a training/ folder but no .run.json: not a folder this tool filled")
    write_text_atomic(path, json.dumps(record, indent=1, sort_keys=True))


def _save_png(path: Path, rgb: np.ndarray) -> None:
    from PIL import Image

    write_with(path, lambda tmp: Image.fromarray(rgb).save(tmp, format="PNG", compress_level=1))


def record_frame(out_dir: Path, fid: str, scenario_index: int, time_s: float, vehicles, frame, profile: Profile,
                 calib_text: str) -> dict[str, float]:
    """Cut the ground truth of one observed frame and write all its files (meta last).

    Args:
        vehicles: the frame's ``VehicleStates``; ``frame`` the ``SensorFrame`` the suite observed.

    Returns the wall time in ms of the ``labels`` and ``writing`` stages.
    """
    from roadside.groundtruth import camera_labels, camera_truth, in_lidar_range, lidar_points_per_vehicle, velo_labels
    from roadside.kitti.calib import parse_calib

    t0 = time.perf_counter()
    rig = profile.rig
    calib = parse_calib(calib_text)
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
    )
    t1 = time.perf_counter()
    paths = frame_paths(out_dir, fid, rig.num_cameras)
    write_points(paths["velodyne"], frame.points)
    write_text_atomic(paths["calib"], calib_text)
    for k in range(rig.num_cameras):
        _save_png(paths[f"image_{k}"], frame.rgb[k])
        write_text_atomic(paths[f"label_{k}"], cam_text[k])
    write_text_atomic(paths["label_velo"], velo_text)
    write_text_atomic(paths["meta"], meta.to_json())  # last: the frame is complete
    t2 = time.perf_counter()
    return {"labels": 1000 * (t1 - t0), "writing": 1000 * (t2 - t1)}


def _record_scenario(task: ScenarioTask, ticks=None) -> list[str]:
    """Worker: run one scenario's SUMO simulation and write its missing frames. Returns the frame ids."""
    from roadside.sensors.suite import sensor_suite
    from roadside.sim.demand import make_scenario, write_scenario
    from roadside.sim.traffic import TrafficSimulation

    profile, out_dir = task.profile, task.out_dir
    rig, ds = profile.rig, profile.dataset
    scenario = make_scenario(ds, task.seed, task.scenario_index)
    net = out_dir / "sumo" / "intersection.net.xml"
    step_s = profile.traffic.step_length_s
    warmup_steps = int(round(ds.warmup_s / step_s))
    end_s = ds.warmup_s + (task.frames + 1) * ds.record_every_steps * step_s
    files = write_scenario(net, scenario, profile.traffic, end_s)
    calib_text = format_calib(calib_from_rig(rig))
    ids = [frame_id(task.first_id + j) for j in range(task.frames)]
    suite = None
    with TrafficSimulation(files.sumocfg, scenario, step_s) as sim:
        sim.advance(warmup_steps)
        for j, fid in enumerate(ids):
            if j:
                sim.advance(ds.record_every_steps)
            if not frame_complete(out_dir, fid, rig.num_cameras):
                if suite is None:
                    suite = sensor_suite(profile, net, task.seed)
                vehicles = sim.vehicles()
                frame = suite.observe(vehicles, np.random.default_rng([task.seed, task.scenario_index, j]))
                record_frame(out_dir, fid, task.scenario_index, sim.time_s, vehicles, frame, profile, calib_text)
            if ticks is not None:
                ticks.put(1)
    return ids


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "roadside": __version__}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_manifest(out_dir: Path, record: dict, splits: dict[str, list[str]], no_lidar_return: dict[str, list[str]]) -> Path:
    """``manifest.json``: the run record, versions, splits, objects without LiDAR return and file hashes."""
    files = sorted(p for p in out_dir.rglob("*") if p.is_file() and not p.name.startswith(".") and p.name != "manifest.json")
    manifest = {
        **record,
        "versions": _versions(),
        "splits": {name: len(ids) for name, ids in splits.items()},
        "objects_without_lidar_return": no_lidar_return,
        "sha256": {str(p.relative_to(out_dir)): file_sha256(p) for p in files},
    }
    path = out_dir / "manifest.json"
    write_text_atomic(path, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return path


def simulate(profile: Profile, out_dir: str | Path, frames: int, seed: int, workers: int = 1,
             progress: bool = True) -> Path:
    """Record ``frames`` frames of the profile's scenarios into ``out_dir``; returns the manifest path.

    ``workers`` scenario processes run side by side (libsumo allows one simulation per process).
    Raises ExportError for an unwritable folder, a folder holding another dataset, or bad arguments.
    """
    from tqdm import tqdm

    from roadside.kitti.meta import read_meta
    from roadside.sim.network import build_network

    out_dir = Path(out_dir)
    if frames < 1:
        raise ExportError(f"--frames must be at least 1, got {frames}")
    if workers < 1:
        raise ExportError(f"--workers must be at least 1, got {workers}")
    if seed < 0:
        raise ExportError(f"--seed must be >= 0, got {seed}")
    _check_writable(out_dir)
    record = _run_record(profile, seed, frames)
    _claim(out_dir, record)
    build_network(profile.traffic, out_dir / "sumo")
    for sub in ["velodyne", "calib", "label_velo", "meta"] + [f"{p}_{k}" for k in range(profile.rig.num_cameras)
                                                            for p in ("image", "label")]:
        (out_dir / "training" / sub).mkdir(parents=True, exist_ok=True)

    counts = frames_per_scenario(frames, profile.dataset.num_scenarios)
    firsts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
    tasks = [ScenarioTask(profile, out_dir, seed, i, int(firsts[i]), n) for i, n in enumerate(counts) if n > 0]
    ctx = multiprocessing.get_context("spawn")
    with ctx.Manager() as manager:
        ticks = manager.Queue()
        with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx) as pool:
            futures = [pool.submit(_record_scenario, t, ticks) for t in tasks]
            with tqdm(total=frames, desc=f"simulate {out_dir.name}", unit="frame", disable=not progress) as bar:
                done = 0
                while done < frames:
                    if all(f.done() for f in futures) and ticks.empty():
                        break
                    try:
                        ticks.get(timeout=0.5)
                    except queue.Empty:
                        continue
                    done += 1
                    bar.update(1)
            results = [f.result() for f in futures]  # re-raises a worker's error here

    splits: dict[str, list[str]] = {name: [] for name in SPLITS}
    for task, ids in zip(tasks, results):
        splits[profile.dataset.split_of(task.scenario_index)].extend(ids)
    (out_dir / "ImageSets").mkdir(exist_ok=True)
    for name, ids in splits.items():
        write_text_atomic(out_dir / "ImageSets" / f"{name}.txt", "".join(f"{i}\n" for i in ids))
    no_return = {}
    for ids in results:
        for fid in ids:
            meta = read_meta(out_dir / "training" / "meta" / f"{fid}.json")
            missing = meta.track_id[meta.num_lidar_points == 0]
            if len(missing):
                no_return[fid] = [str(t) for t in missing]
    return write_manifest(out_dir, record, splits, no_return)


def dataset_record_fingerprint(profile: Profile) -> str:
    """Hash of what a profile's dataset depends on (the rig, traffic, dataset and label configs)."""
    from roadside.config import fingerprint

    return fingerprint({"version": DATASET_VERSION, "rig": profile.rig, "traffic": profile.traffic,
                        "dataset": profile.dataset, "labels": profile.labels})


def default_dataset_dir(profile: Profile) -> Path:
    """``data/<profile>-<fingerprint>``: a new folder whenever a setting the data depends on changes."""
    from roadside.paths import DATA_DIR

    return DATA_DIR / f"{profile.name}-{dataset_record_fingerprint(profile)}"


def ensure_dataset(profile: Profile, out_dir: str | Path | None = None, workers: int = 2) -> Path:
    """The profile's dataset folder, simulated (or finished, if interrupted) only when its manifest is missing.

    Returns the folder; ``KittiDataset(folder)`` reads it.
    """
    out_dir = Path(out_dir) if out_dir is not None else default_dataset_dir(profile)
    manifest = out_dir / "manifest.json"
    if manifest.is_file():
        record = _run_record(profile, profile.dataset.seed, profile.dataset.frames)
        if same_data(json.loads(manifest.read_text()), record):
            return out_dir
    simulate(profile, out_dir, profile.dataset.frames, profile.dataset.seed, workers=workers)
    return out_dir
