"""Starting, recognising and stopping the stack's processes.

Each process leads its own session (so a signal to its group reaches what it started, and
a Ctrl-C in the terminal does not). A process is recognised by its pid and its start time
from /proc, so nothing ever signals a process that merely reused a recorded pid.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path

from services.stack.state import Proc


def start_time(pid: int) -> str | None:
    """The process's start time (clock ticks since boot), or None if gone or a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    if fields[0] in ("Z", "X"):
        return None
    return fields[19]


def alive(proc: Proc) -> bool:
    return proc.pid > 0 and start_time(proc.pid) == proc.started


def reap(pid: int) -> None:
    """Collect the exit status of a child of this process (so it leaves no zombie)."""
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)


def describe_exit(returncode: int) -> str:
    """`Popen.returncode` in words: "exit 1", "killed by SIGKILL"."""
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exit {returncode}"


def spawn(proc: Proc, env: dict[str, str] | None = None) -> subprocess.Popen:
    """Start `proc.cmd` (output appended to `proc.log`) and record its pid and start time.

    Keep the Popen to learn how it exits: one dropped while its process runs is reaped by
    the subprocess module behind the caller's back.
    """
    log = Path(proc.log)
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "ab") as out:
        popen = subprocess.Popen(
            proc.cmd,
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
            preexec_fn=_lower_priority(proc.nice) if proc.nice else None,
        )
    proc.pid = popen.pid
    proc.started = start_time(popen.pid) or "?"
    return popen


def _lower_priority(nice: int):
    """Run in the child before exec, after it leads its new session: lower its priority.
    Linux schedules a session as one autogroup, and a plain nice only counts within it, so
    the autogroup's nice is set too (best effort: absent without autogroups)."""

    def lower() -> None:
        os.nice(nice)
        with contextlib.suppress(OSError):
            Path("/proc/self/autogroup").write_text(str(nice))

    return lower


def tail(path: str, lines: int = 15) -> str:
    try:
        text = Path(path).read_text(errors="replace")
    except OSError:
        return "(no log)"
    return "\n".join(text.splitlines()[-lines:])


def stop(procs: list[Proc], grace: float) -> list[str]:
    """SIGTERM each live process group (workers first, Redis last), SIGKILL after `grace`;
    returns the names that needed the SIGKILL."""
    order = sorted(procs, key=lambda p: (p.name == "redis", not p.name.startswith("worker")))
    live = [p for p in order if alive(p)]
    for p in live:
        with contextlib.suppress(ProcessLookupError):  # each leads its own session
            os.killpg(p.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline and any(alive(p) for p in live):
        for p in live:
            reap(p.pid)
        time.sleep(0.1)
    killed = []
    for p in live:
        if alive(p):
            killed.append(p.name)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
    for p in live:
        for _ in range(50):
            reap(p.pid)
            if not alive(p):
                break
            time.sleep(0.05)
    return killed
