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
last, so a frame is complete exactly when its meta file exists. The worker processes die with the
process that started them (:mod:`roadside.dataset.pool`); a run that is interrupted or killed and
started again first deletes the temporary files the dead run left, then replays each scenario's
SUMO run (cheap) and renders only the missing frames. The random numbers of frame ``j`` of
scenario ``i`` come from ``default_rng([seed, i, j])``, so a resumed run writes the same bytes as an
uninterrupted one.
"""

from __future__ import annotations

import queue
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from roadside.atomic import UnwritablePath, check_output_folder, remove_stale_temporaries, write_text_atomic
from roadside.config import Profile
from roadside.dataset.manifest import (
    ExportError,
    claim_folder,
    run_record,
    write_manifest,
)
from roadside.dataset.pool import scenario_pool
from roadside.dataset.raypool import ray_session
from roadside.dataset.record import ScenarioTask, record_scenario
from roadside.kitti.dataset import SPLITS
from roadside.kitti.meta import read_meta
from roadside.sim.network import build_network

#: Where the scenario tasks run: the process pool, or Ray.
EXECUTORS = ("pool", "ray")


def frames_per_scenario(frames: int, num_scenarios: int) -> list[int]:
    """Spread ``frames`` over the scenarios as evenly as possible (earlier scenarios take the remainder)."""
    base, extra = divmod(frames, num_scenarios)
    return [base + (1 if i < extra else 0) for i in range(num_scenarios)]


def _check_writable(out_dir: Path) -> None:
    try:
        check_output_folder(out_dir)
    except UnwritablePath as err:
        raise ExportError(f"{out_dir}: cannot write the dataset there ({err.problem})") from None


def simulate(profile: Profile, out_dir: str | Path, frames: int, seed: int, workers: int = 1,
             progress: bool = True, executor: str = "pool", address: str | None = None) -> Path:
    """Record ``frames`` frames of the profile's scenarios into ``out_dir``; returns the manifest path.

    ``workers`` scenario processes run side by side (libsumo allows one simulation per process), on
    the process pool (``executor="pool"``) or as Ray tasks (``"ray"``: a local Ray of ``workers``
    CPUs, or the cluster at ``address``, whose nodes must share ``out_dir``); each scenario is
    deterministic, so both write the same bytes.
    Raises ExportError for an unwritable folder, a folder holding another dataset, or bad arguments.
    """
    out_dir = Path(out_dir)
    if frames < 1:
        raise ExportError(f"--frames must be at least 1, got {frames}")
    if workers < 1:
        raise ExportError(f"--workers must be at least 1, got {workers}")
    if seed < 0:
        raise ExportError(f"--seed must be >= 0, got {seed}")
    if executor not in EXECUTORS:
        raise ExportError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if address and executor != "ray":
        raise ExportError("--address joins a Ray cluster: it needs --executor ray")
    record = run_record(profile, seed, frames)
    prepare_folder(profile, out_dir, record)
    counts = frames_per_scenario(frames, profile.dataset.num_scenarios)
    firsts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
    tasks = [ScenarioTask(profile, out_dir, seed, i, int(firsts[i]), n) for i, n in enumerate(counts) if n > 0]
    results = run_scenarios(tasks, workers, desc=f"simulate {out_dir.name}", progress=progress, executor=executor,
                            address=address)
    splits: dict[str, list[str]] = {name: [] for name in SPLITS}
    for task, ids in zip(tasks, results):
        splits[profile.dataset.split_of(task.scenario_index)].extend(ids)
    return finish_folder(out_dir, record, splits)


def prepare_folder(profile: Profile, out_dir: Path, record: dict) -> None:
    """Check the folder is writable and claim it for ``record``; write the network and the empty KITTI tree."""
    _check_writable(out_dir)
    claim_folder(out_dir, record)
    remove_stale_temporaries(out_dir)  # what a killed run was writing when it died
    build_network(profile.traffic, out_dir / "sumo")
    for sub in ["velodyne", "calib", "label_velo", "meta"] + [f"{p}_{k}" for k in range(profile.rig.num_cameras)
                                                            for p in ("image", "label")]:
        (out_dir / "training" / sub).mkdir(parents=True, exist_ok=True)


def run_scenarios(tasks: list[ScenarioTask], workers: int, desc: str, progress: bool = True, executor: str = "pool",
                  address: str | None = None) -> list[list[str]]:
    """Record the scenario tasks in a pool of ``workers`` processes (which die with this one), or as Ray
    tasks (``executor="ray"``); the frame ids of each task, in order."""
    frames = sum(t.frames for t in tasks)
    if executor == "ray":
        return _run_scenarios_ray(tasks, workers, address, desc, progress)
    with scenario_pool(min(workers, len(tasks))) as (pool, ticks):
        futures = [pool.submit(record_scenario, t) for t in tasks]
        with tqdm(total=frames, desc=desc, unit="frame", disable=not progress) as bar:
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
        return [f.result() for f in futures]  # re-raises a worker's error here


def _run_scenarios_ray(tasks: list[ScenarioTask], workers: int, address: str | None, desc: str,
                       progress: bool) -> list[list[str]]:
    """:func:`run_scenarios` on Ray: one task per scenario, progress by finished scenario (in frames)."""
    with ray_session(workers, address) as ray:
        remote = ray.remote(num_cpus=1)(record_scenario)
        refs = [remote.remote(t) for t in tasks]
        frames_of = {ref: t.frames for ref, t in zip(refs, tasks)}
        with tqdm(total=sum(frames_of.values()), desc=desc, unit="frame", disable=not progress) as bar:
            pending = list(refs)
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                ray.get(done)  # re-raises a task's error here
                bar.update(frames_of[done[0]])
        return ray.get(refs)


def finish_folder(out_dir: Path, record: dict, splits: dict[str, list[str]]) -> Path:
    """Write ``ImageSets/<split>.txt`` and, last, ``manifest.json`` (which marks the folder finished)."""
    (out_dir / "ImageSets").mkdir(exist_ok=True)
    for name, ids in splits.items():
        write_text_atomic(out_dir / "ImageSets" / f"{name}.txt", "".join(f"{i}\n" for i in ids))
    no_return = {}
    for ids in splits.values():
        for fid in ids:
            meta = read_meta(out_dir / "training" / "meta" / f"{fid}.json")
            missing = meta.track_id[meta.num_lidar_points == 0]
            if len(missing):
                no_return[fid] = [str(t) for t in missing]
    return write_manifest(out_dir, record, splits, no_return)


