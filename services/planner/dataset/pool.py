"""Run dataset work one task per fresh worker process, so a task's result never depends on
what a process did before and a crash takes only that task with it."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from shared.worker_pool import worker_pool


def run_isolated(
    fn: Callable[..., Any],
    tasks: dict[Hashable, tuple],
    workers: int,
    done: Callable[[Hashable, Any], None],
    died: Callable[[Hashable], None],
) -> None:
    """Call `fn(*args)` for each task, `workers` at a time, each in a process of its own.
    `done(key, result)` is called in this process as each finishes; `died(key)` for each
    task that was running when a worker process died (a segfault, the OOM killer), after
    which the rest go on in a new pool. An exception `fn` raises is `done`'s to see: give
    `fn` its own error handling."""
    pending = list(tasks)
    while pending:
        with worker_pool(workers, max_tasks_per_child=1) as pool:
            running = {pool.submit(fn, *tasks[k]): k for k in pending[:workers]}
            queue = pending[workers:]
            try:
                while running:
                    finished, _ = wait(running, return_when=FIRST_COMPLETED)
                    for future in finished:
                        key = running.pop(future)
                        done(key, future.result())
                        pending.remove(key)
                        if queue:
                            nxt = queue.pop(0)
                            running[pool.submit(fn, *tasks[nxt])] = nxt
            except BrokenProcessPool:
                for key in running.values():
                    died(key)
                    pending.remove(key)
