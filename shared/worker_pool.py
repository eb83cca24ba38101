"""Process pools whose workers do not outlive the process that started them.

A pool's workers are plain processes: when the process that owns the pool is killed
(`kill`, a session's end), they go on with the work they hold, as orphans, using CPU
that later measurements then share. Each worker here asks the kernel to be sent SIGTERM
when its parent dies (Linux `prctl(PR_SET_PDEATHSIG)`; elsewhere a no-op).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing.context import BaseContext

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Pool initializer: end this process when `parent` (the pool's owner) dies."""
    if sys.platform != "linux":
        return
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent:  # it died before the request was made
        os.kill(os.getpid(), signal.SIGTERM)


def worker_pool(
    workers: int, *, mp_context: BaseContext | None = None, max_tasks_per_child: int | None = None
) -> ProcessPoolExecutor:
    """A `ProcessPoolExecutor` of `workers` processes that end when this process does."""
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp_context,
        max_tasks_per_child=max_tasks_per_child,
        initializer=die_with_parent,
        initargs=(os.getpid(),),
    )
