"""Silence the C-level chatter of PyBullet (its build time, `argv[0]=`)."""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager

_LIBC = ctypes.CDLL(None)


@contextmanager
def _silenced(stream) -> Iterator[None]:
    stream.flush()
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):  # stream replaced, as under pytest capture
        yield
        return
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        _LIBC.fflush(None)  # C stdio buffers its output: drop it before the stream comes back
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


@contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send what C code writes to stdout and stderr to /dev/null meanwhile."""
    with ExitStack() as stack:
        stack.enter_context(_silenced(sys.stdout))
        stack.enter_context(_silenced(sys.stderr))
        yield
