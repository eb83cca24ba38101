"""Process pools whose workers do not outlive the process that started them.

A pool's workers are plain processes: when the process that owns the pool is killed
(`kill`, a session's end), they go on with the work they hold, as orphans, using CPU
that later measurements then share. Each worker here asks the kernel to be sent SIGTERM
when its parent dies (Linux `prctl(PR_SET_PDEATHSIG)`; elsewhere a no-op).

The kernel sends it when the *thread* that started the worker ends: the callers here
submit from the thread that owns the pool, and a pool's replacement workers come from its
manager thread, which outlives them. A worker's own children (K*'s process) are not
covered; they end with their own timeouts. Under the `forkserver` start method a worker's
parent is the server, not the owner, so such pools start their workers by `spawn`.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context, get_start_method
from multiprocessing.context import BaseContext

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Pool initializer: end this process when `parent` (the pool's owner) dies."""
    if sys.platform != "linux":
        return
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
    libc.prctl.restype = ctypes.c_int
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0) != 0:
        return  # not granted: the worker lives as any pool's would
    if os.getppid() != parent:  # it died before the request was made
        os.kill(os.getpid(), signal.SIGTERM)


def worker_pool(
    workers: int, *, mp_context: BaseContext | None = None, max_tasks_per_child: int | None = None
) -> ProcessPoolExecutor:
    """A `ProcessPoolExecutor` of `workers` processes that end when this process does."""
    method = mp_context.get_start_method() if mp_context else get_start_method()
    if method == "forkserver":  # the workers' parent would be the server (module doc)
        mp_context = get_context("spawn")
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp_context,
        max_tasks_per_child=max_tasks_per_child,
        initializer=die_with_parent,
        initargs=(os.getpid(),),
    )
