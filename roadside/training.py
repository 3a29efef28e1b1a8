"""The training stage of ``make reproduce``: every detector the notebooks use, trained before they run.

Two lanes share the machine: the **camera lane** trains the profile's YOLO detector and then the
Table 3 models (``detect2d.compare``); the **LiDAR lane** trains the PointPillars variants the profile
names in ``detect3d.trained`` (``roadside360`` first, then the ``paper`` variant and, under ``cpu``, the
z-fixed and 100 m variants). On a 2-core CPU each lane gets one core and they run side by side:
neither network keeps two threads busy (two torch threads beside another job wait on each other at
every op), so two one-thread lanes finish the stage in about the time of the longer lane instead of
the sum of both. Every run is keyed by its configuration and data (``detect2d.train.profile_run_dir``,
``detect3d.train.default_run_dir``) and resumes, so an interrupted stage picks up where it stopped
and a finished one returns at once; notebooks 03-07 then find the same runs through
:mod:`roadside.pipeline`.

``python -m roadside train --profile cpu`` runs both lanes (each in its own process, logging to
``build/logs/train-<lane>.log``, a status line per lane every minute); ``--lane camera`` or
``--lane lidar`` runs one lane in this process.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from roadside.config import Profile
from roadside.dataset.pool import die_with_parent
from roadside.detect2d.train import profile_run_dir, train
from roadside.detect3d.train import ensure_trained

#: The lanes in the order they are listed; each trains its runs one after the other.
LANES = ("camera", "lidar")


@dataclass(frozen=True)
class LaneRun:
    """One finished run of a lane: what it is, where it lives, how long its training took (minutes)."""

    lane: str
    name: str
    run_dir: Path
    train_minutes: float


def camera_lane(profile: Profile, data_root: str | Path, threads: int = 0) -> list[LaneRun]:
    """Train (or return) the profile's camera detector, then each Table 3 model, on ``threads`` CPU
    threads (0: every core; not part of a run's key)."""

    cfg = profile.detect2d
    configs = [cfg] + [cfg.variant(m) for m in cfg.compare.models]
    done, seen = [], set()
    for c in configs:
        run_dir = profile_run_dir(c, data_root)
        if run_dir in seen:  # a Table 3 model whose budget is the profile's own is the same run
            continue
        seen.add(run_dir)
        result = train(dataclasses.replace(c, train=dataclasses.replace(c.train, threads=threads)), data_root, run_dir)
        done.append(LaneRun("camera", c.model_name, Path(result.run_dir), result.train_minutes))
    return done


def lidar_lane(profile: Profile, data_root: str | Path, threads: int = 0,
               variants: tuple[str, ...] | None = None) -> list[LaneRun]:
    """Train (or return) PointPillars for each of ``variants`` (None: the profile's ``detect3d.trained``)
    under the profile's budget, on ``threads`` CPU threads (0: the profile's ``detect3d.train.threads``)."""

    if threads:
        profile = dataclasses.replace(profile, detect3d=dataclasses.replace(
            profile.detect3d, train=dataclasses.replace(profile.detect3d.train, threads=threads)))
    done = []
    for variant in variants or profile.detect3d.trained:
        result = ensure_trained(profile, variant, data_root)
        done.append(LaneRun("lidar", variant, Path(result.run_dir), result.train_minutes))
    return done


def run_lane(lane: str, profile: Profile, data_root: str | Path, threads: int = 0) -> list[LaneRun]:
    """One lane (``camera`` or ``lidar``) in this process."""
    if lane == "camera":
        return camera_lane(profile, data_root, threads)
    if lane == "lidar":
        return lidar_lane(profile, data_root, threads)
    raise ValueError(f"lane must be one of {LANES}, got {lane!r}")


def lane_threads(cores: int | None = None, lanes: int = len(LANES)) -> int:
    """CPU threads per lane when ``lanes`` lanes share ``cores`` cores (at least 1).

    >>> lane_threads(2), lane_threads(16), lane_threads(1)
    (1, 8, 1)
    """
    cores = cores if cores is not None else (os.cpu_count() or 1)
    return max(1, cores // lanes)


def last_status(log: str | Path, width: int = 110) -> str:
    """The last progress line of a lane's log: its text after the last carriage return or newline
    (tqdm and ultralytics redraw one line with ``\\r``), ANSI escapes dropped, cut to ``width``.

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "lane.log"
    >>> _ = p.write_text("start\\nepoch 1:  10%\\repoch 1:  20%\\x1b[K\\r")
    >>> last_status(p)
    'epoch 1:  20%'
    """
    path = Path(log)
    if not path.is_file():
        return "(no output yet)"
    with path.open("rb") as f:
        f.seek(max(0, path.stat().st_size - 8192))
        tail = f.read().decode("utf-8", "replace")
    tail = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", tail)
    pieces = [p.strip() for p in re.split(r"[\r\n]", tail) if p.strip()]
    return (pieces[-1] if pieces else "(no output yet)")[:width]


def run_lanes(commands: dict[str, list[str]], log_dir: str | Path, poll_s: float = 60.0, label: str = "train") -> int:
    """Each of ``commands`` (lane name -> argv) in its own child process side by side, output to
    ``log_dir/<label>-<lane>.log``; prints each lane's last progress line every ``poll_s`` seconds and
    ends the children that still run when this returns (also on an exception or Ctrl-C); a child is
    killed by the kernel if this process dies without returning (``dataset.pool.die_with_parent``). Returns 0, or
    the first non-zero exit status (naming the lane and its log on stderr)."""
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    children = {}
    for lane, cmd in commands.items():
        log = log_dir / f"{label}-{lane}.log"
        handle = log.open("ab")
        proc = subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT,
                                preexec_fn=functools.partial(die_with_parent, os.getpid()))
        children[lane] = (proc, log, handle)
        print(f"{label}: {lane} lane started, log {log}", flush=True)
    status = 0
    start = last = time.monotonic()
    try:
        while any(proc.poll() is None for proc, _, _ in children.values()):
            time.sleep(min(1.0, poll_s))
            if time.monotonic() - last < poll_s:
                continue
            last = time.monotonic()
            minutes = (last - start) / 60
            for lane, (proc, log, _) in children.items():
                state = "running" if proc.poll() is None else f"exit {proc.returncode}"
                print(f"{label} [{minutes:5.1f} min] {lane:6s} {state}: {last_status(log)}", flush=True)
    finally:
        for lane, (proc, log, handle) in children.items():
            if proc.poll() is None:
                proc.terminate()
                proc.wait()
            handle.close()
            if proc.returncode and not status:
                status = proc.returncode
                print(f"{label}: the {lane} lane failed (exit {proc.returncode}); see {log}", file=sys.stderr)
    return status


def train_all(profile_name: str, data_root: str | Path, log_dir: str | Path, cores: int | None = None,
              poll_s: float = 60.0) -> int:
    """Both lanes side by side (:func:`run_lanes`), each in a child process ``python -m roadside train
    --lane L`` with :func:`lane_threads` threads, output to ``log_dir/train-<lane>.log``. Returns 0, or
    the first non-zero exit status."""
    threads = lane_threads(cores)
    print(f"train: {len(LANES)} lanes on {threads} thread(s) each", flush=True)
    return run_lanes({lane: [sys.executable, "-m", "roadside", "train", "--profile", profile_name, "--data",
                             str(data_root), "--lane", lane, "--threads", str(threads)] for lane in LANES},
                     log_dir, poll_s)
