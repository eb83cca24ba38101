"""The stack's workers plan at a lower CPU priority than its services: a spawned process
with `nice` runs niced, its session's autogroup too (where the kernel has autogroups)."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

from services.stack.processes import spawn
from services.stack.stack import WORKER_NICE, StackConfig, _plan
from services.stack.state import Proc


def _nice(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[16])


def test_a_niced_process_runs_niced_in_a_niced_autogroup(tmp_path):
    cmd = [sys.executable, "-c", "import time; time.sleep(30)"]
    plain = Proc(name="plain", cmd=cmd, log=str(tmp_path / "plain.log"))
    niced = Proc(name="niced", cmd=cmd, log=str(tmp_path / "niced.log"), nice=WORKER_NICE)
    popens = [spawn(plain), spawn(niced)]
    try:
        base = os.nice(0)
        assert _nice(plain.pid) == base
        assert _nice(niced.pid) == min(base + WORKER_NICE, 19)
        group = Path(f"/proc/{niced.pid}/autogroup")
        if group.exists():
            assert group.read_text().split()[-1] == str(WORKER_NICE)
    finally:
        for popen in popens:
            popen.kill()
            with contextlib.suppress(Exception):
                popen.wait(5)


def test_only_the_workers_are_niced(tmp_path):
    state = _plan(StackConfig(workers=2, renderer=False, model=None), tmp_path, {})
    nices = {p.name: p.nice for p in state.processes}
    assert {n: v for n, v in nices.items() if n.startswith("worker")} == {
        "worker-1": WORKER_NICE,
        "worker-2": WORKER_NICE,
    }
    assert all(v == 0 for n, v in nices.items() if not n.startswith("worker"))
