"""The scenario process pool: spawned workers and a queue they report to, all ending with the parent.

A killed parent (``kill -9``) cannot shut its pool down, and its children (each worker holds a SUMO
run and a renderer, about 660 MB) would run on, adopted by init. So every worker the pool starts
runs :func:`die_with_parent` first: on Linux the kernel sends it SIGKILL when the parent dies
(``prctl(PR_SET_PDEATHSIG)``); elsewhere a thread watches the parent. Either way a child whose
parent is already gone when it starts ends at once.

The queue is a plain ``multiprocessing`` queue, handed to each worker when it starts (the way such
a queue must be shared); a task reports through :func:`tick`. A ``Manager`` queue, which can be
passed to each task instead, costs a process of its own: spawning it and importing the parent's
main module in it took 1.8 s of every pool's start, before the first worker ran (measured on the
2-core machine, 2026-12-21).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1

#: The pool's queue, in a worker process (set by :func:`_start_worker`); None elsewhere.
_TICKS = None


def _set_parent_death_signal() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; whether that worked."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int, every_s: float = 1.0) -> None:
    while os.getppid() == parent_pid:
        time.sleep(every_s)
    os._exit(1)


def die_with_parent(parent_pid: int) -> None:
    """Initializer of a child of ``parent_pid``: the child ends when that process does."""
    if not _set_parent_death_signal():
        threading.Thread(target=_watch_parent, args=(parent_pid,), name="watch-parent", daemon=True).start()
    if os.getppid() != parent_pid:  # the parent died before the death signal was set
        os._exit(1)


def _start_worker(parent_pid: int, ticks) -> None:
    """Initializer of a pool worker: die with the parent, and keep the pool's queue for :func:`tick`."""
    global _TICKS
    die_with_parent(parent_pid)
    # a pool whose queue nobody reads (the placement study's) must not hang this worker's exit on a
    # full pipe: ticks not yet sent when the worker ends are dropped (they only count progress)
    ticks.cancel_join_thread()
    _TICKS = ticks


def tick(value: object = 1) -> None:
    """Put ``value`` to the queue of the pool this process works for; nothing outside a pool worker."""
    if _TICKS is not None:
        _TICKS.put(value)


@contextlib.contextmanager
def scenario_pool(workers: int) -> Iterator[tuple[ProcessPoolExecutor, object]]:
    """``(pool, queue)``: ``workers`` spawned processes, each dying with this one, and the queue their
    tasks put to with :func:`tick`."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_start_worker,
                                 initargs=(os.getpid(), queue)) as pool:
            yield pool, queue
    finally:
        queue.close()
        queue.join_thread()
