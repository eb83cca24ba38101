"""Silence the C-level chatter of PyBullet (its build time, `argv[0]=`).

File descriptors belong to the process, not to a thread: two threads that each saved and
restored stdout around their own PyBullet calls could restore each other's /dev/null and
silence the process for good. So the redirection is shared: the first thread in silences,
the last one out restores (the scorer renders in a background thread beside the planner).
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_LIBC = ctypes.CDLL(None)
_LOCK = threading.Lock()
_depth = 0
_saved: list[tuple[int, int]] = []  # (fd, its saved duplicate) while silenced


def _fileno(stream) -> int | None:
    try:
        return stream.fileno()
    except (AttributeError, OSError, ValueError):  # stream replaced, as under pytest capture
        return None


def _silence() -> None:
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
            fd = _fileno(stream)
            if fd is None:
                continue
            _saved.append((fd, os.dup(fd)))
            os.dup2(devnull, fd)
    finally:
        os.close(devnull)


def _restore() -> None:
    _LIBC.fflush(None)  # C stdio buffers its output: drop it before the streams come back
    while _saved:
        fd, saved = _saved.pop()
        os.dup2(saved, fd)
        os.close(saved)


@contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send what C code writes to stdout and stderr to /dev/null meanwhile (Python writes
    from other threads in that time go there too)."""
    global _depth
    with _LOCK:
        if _depth == 0:
            _silence()
        _depth += 1
    try:
        yield
    finally:
        with _LOCK:
            _depth -= 1
            if _depth == 0:
                _restore()
