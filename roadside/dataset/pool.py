"""The scenario process pool: spawned workers and a queue they report to, all ending with the parent.

A killed parent (``kill -9``) cannot shut its pool down, and its children (each worker holds a SUMO
run and a renderer, about 660 MB) would run on, adopted by init. So every child the pool starts, the
workers and the Manager process behind the queue, runs :func:`die_with_parent` first: on Linux the
kernel sends it SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``); elsewhere a thread
watches the parent. Either way a child whose parent is already gone when it starts ends at once.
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
from multiprocessing.managers import SyncManager

PR_SET_PDEATHSIG = 1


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


@contextlib.contextmanager
def scenario_pool(workers: int) -> Iterator[tuple[ProcessPoolExecutor, object]]:
    """``(pool, queue)``: ``workers`` spawned processes and a Manager queue their tasks may put to;
    every one of these processes dies with this one."""
    ctx = multiprocessing.get_context("spawn")
    manager = SyncManager(ctx=ctx)
    manager.start(die_with_parent, (os.getpid(),))
    with manager:
        queue = manager.Queue()
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=die_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            yield pool, queue
