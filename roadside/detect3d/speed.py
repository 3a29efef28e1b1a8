"""Sweeps per second of a LiDAR detector, with torch held to a set number of CPU threads (and restored after)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from roadside.detections.boxes3d import Detections3D


class torch_threads:
    """Context manager: torch runs on ``n`` CPU threads inside (0 leaves the setting as it is)."""

    def __init__(self, n: int):
        self.n = int(n)

    def __enter__(self):
        import torch  # deferred: the classical baseline is timed without torch

        self.before = torch.get_num_threads()
        if self.n:
            torch.set_num_threads(self.n)
        return self

    def __exit__(self, *exc):
        import torch  # deferred: the classical baseline is timed without torch

        torch.set_num_threads(self.before)
        return False


def time_detector(detect: Callable[[np.ndarray], Detections3D], sweeps: Sequence[np.ndarray], warmup: int = 2,
                  threads: int = 1) -> dict:
    """CPU speed of a detector, one sweep at a time.

    Args:
        detect: sweep ``(N, 4)`` -> detections; when it has ``last_stage_ms`` (``PillarsDetector``),
            the stages are reported too.
        sweeps: the sweeps to time (each once, after ``warmup`` runs of the first).
        threads: torch CPU threads while timing (1: on a shared 2-core machine two threads wait on each other).

    Returns:
        ``fps`` (1000 / median ms), ``ms`` (median), ``fps_best`` (fastest sweep), ``stages_ms``
        (medians per stage, if known), ``threads``, ``sweeps``.
    """
    if not len(sweeps):
        raise ValueError("time_detector needs at least one sweep")
    totals, stages = [], []
    with torch_threads(threads):
        for i, pts in enumerate([sweeps[0]] * warmup + list(sweeps)):
            t0 = time.perf_counter()
            detect(pts)
            dt = time.perf_counter() - t0
            if i >= warmup:
                totals.append(1e3 * dt)
                if getattr(detect, "last_stage_ms", None):
                    stages.append(dict(detect.last_stage_ms))
    ms = float(np.median(totals))
    out = {"fps": round(1e3 / ms, 2), "ms": round(ms, 2), "fps_best": round(1e3 / float(np.min(totals)), 2),
           "threads": threads, "sweeps": len(totals)}
    if stages:
        out["stages_ms"] = {k: round(float(np.median([s[k] for s in stages])), 2) for k in stages[0]}
    return out
