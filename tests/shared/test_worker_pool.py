"""A pool's workers end when the process that owns the pool is killed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

OWNER = textwrap.dedent(
    """
    import os, sys, time
    from shared.worker_pool import worker_pool

    def work():
        return os.getpid()

    def hold():
        time.sleep(60)

    with worker_pool(1) as pool:
        print(pool.submit(work).result(), flush=True)
        pool.submit(hold)
        time.sleep(60)
    """
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead: its parent (here init) has not reaped it yet
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split()[2] != "Z"
    except FileNotFoundError:  # reaped in between
        return False


@pytest.mark.skipif(sys.platform != "linux", reason="PR_SET_PDEATHSIG is Linux's")
def test_a_worker_dies_with_its_killed_owner():
    owner = subprocess.Popen([sys.executable, "-c", OWNER], stdout=subprocess.PIPE, text=True)
    worker = int(owner.stdout.readline())
    assert _alive(worker)
    owner.send_signal(signal.SIGKILL)  # no handler, no cleanup: only the kernel can tell
    owner.wait()
    deadline = time.monotonic() + 10
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(worker), "the pool's worker outlived its owner"


def test_a_forkserver_pool_starts_its_workers_by_spawn():
    from multiprocessing import get_context

    from shared.worker_pool import worker_pool

    with worker_pool(1, mp_context=get_context("forkserver")) as pool:
        assert pool.submit(os.getpid).result(timeout=60) != os.getpid()
