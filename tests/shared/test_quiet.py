"""Silencing PyBullet from two threads at once leaves stdout working afterwards."""

from __future__ import annotations

import os
import sys
import threading

from shared.world.quiet import quiet_stdout


def test_overlapping_threads_give_stdout_back(tmp_path, monkeypatch):
    out, err = open(tmp_path / "out", "w"), open(tmp_path / "err", "w")  # noqa: SIM115
    monkeypatch.setattr(sys, "stdout", out)
    monkeypatch.setattr(sys, "stderr", err)
    inside, leave_first = threading.Event(), threading.Event()

    def first() -> None:
        with quiet_stdout():
            inside.set()
            leave_first.wait(5)
            os.write(out.fileno(), b"hidden\n")

    thread = threading.Thread(target=first)
    thread.start()
    inside.wait(5)
    with quiet_stdout():  # enters after the first, leaves after it: not nested in order
        leave_first.set()
        thread.join(5)
        os.write(out.fileno(), b"hidden too\n")
    os.write(out.fileno(), b"seen\n")
    out.close()
    err.close()
    assert (tmp_path / "out").read_text() == "seen\n"
