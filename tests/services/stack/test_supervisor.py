"""The supervisor's restart policy on stand-in processes (shell one-liners), its watch loop
in a thread: a process that exits is restarted and counted, one that keeps crashing as it
starts is given up on and says so, a held one stays down; counts reach Redis."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

from services.planner import process_report
from services.stack.processes import start_time
from services.stack.redis_server import start_redis
from services.stack.stack import free_port, start_service, stop_service
from services.stack.state import Proc, RestartPolicy, StackState, state_file
from services.stack.supervisor import Supervisor


@pytest.fixture(scope="module")
def redis_url(tmp_path_factory):
    port = free_port()
    proc = start_redis(port, tmp_path_factory.mktemp("redis"))
    yield f"redis://127.0.0.1:{port}/0"
    proc.kill()
    proc.wait()


def shell(name: str, script: str, directory: Path) -> Proc:
    return Proc(name=name, cmd=["/bin/sh", "-c", script], log=str(directory / f"{name}.log"))


def state_of(directory: Path, procs: list[Proc], policy: RestartPolicy, redis_url="") -> StackState:
    me = os.getpid()
    return StackState(
        dir=str(directory),
        redis_url=redis_url,
        planner_url="",
        scorer_url=None,
        renderer_url=None,
        model=None,
        workers=0,
        processes=procs,
        policy=policy,
        supervisor=Proc(name="supervisor", cmd=[], log="", pid=me, started=start_time(me)),
    )


class Watching:
    """A supervisor started and watching in a thread; stops it and its processes after."""

    def __init__(self, directory: Path, state: StackState) -> None:
        self.directory = directory
        self.supervisor = Supervisor(directory, state)
        self.thread = threading.Thread(target=self.supervisor.watch, daemon=True)

    def __enter__(self) -> Watching:
        self.supervisor.start()
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        from services.stack.processes import stop

        self.supervisor.stop.set()
        self.thread.join(timeout=5)
        stop(self.supervisor.state.processes, grace=2.0)

    def until(self, check, timeout: float = 10.0) -> StackState:
        """Poll the recorded state until `check(state)` holds."""
        deadline = time.monotonic() + timeout
        while True:
            state = StackState.read(state_file(self.directory))
            if check(state):
                return state
            assert time.monotonic() < deadline, state
            time.sleep(0.05)


def test_the_policy_backs_off_doubling_and_gives_up():
    policy = RestartPolicy(backoff=0.5, max_backoff=4.0, max_quick_exits=5)
    assert [policy.delay(n) for n in range(5)] == [0.5, 1.0, 2.0, 4.0, 4.0]
    assert not policy.gives_up(4) and policy.gives_up(5)


def test_a_process_that_dies_is_restarted_and_counted(tmp_path, redis_url):
    proc = shell("worker-1", "sleep 0.3; exit 3", tmp_path)
    policy = RestartPolicy(backoff=0.05, min_uptime=0.1)
    with Watching(tmp_path, state_of(tmp_path, [proc], policy, redis_url)) as w:
        state = w.until(lambda s: s.processes[0].restarts >= 2)
        p = state.processes[0]
        assert p.last_exit == "exit 3" and p.quick_exits == 0 and p.state in ("up", "backoff")
        time.sleep(0.3)  # the loop publishes after it records
        from redis import Redis

        [report] = process_report.read(Redis.from_url(redis_url))
        assert report.name == "worker-1" and report.restarts >= 2


def test_a_process_that_keeps_crashing_as_it_starts_is_given_up_and_says_so(tmp_path):
    proc = shell("scorer", "echo 'no checkpoint'; exit 1", tmp_path)
    policy = RestartPolicy(backoff=0.01, min_uptime=5.0, max_quick_exits=3)
    with Watching(tmp_path, state_of(tmp_path, [proc], policy)) as w:
        state = w.until(lambda s: s.processes[0].state == "gave-up")
        p = state.processes[0]
        assert p.restarts == 2 and p.quick_exits == 3  # started 3 times, exited 3 times
        assert p.note == (
            f"exited 3 times in a row within 5 s of starting (last: exit 1); "
            f"not restarted; see {proc.log}"
        )
        time.sleep(0.3)
        assert StackState.read(state_file(tmp_path)).processes[0].restarts == 2  # left down
        assert "no checkpoint" in Path(proc.log).read_text()


@pytest.mark.slow
def test_a_held_process_stays_down_until_started_again(tmp_path):
    proc = shell("renderer", "exec sleep 60", tmp_path)
    policy = RestartPolicy(backoff=0.01, min_uptime=0.1)
    with Watching(tmp_path, state_of(tmp_path, [proc], policy)) as w:
        first = w.until(lambda s: s.processes[0].state == "up").processes[0]
        stop_service(tmp_path, "renderer", grace=2.0)
        held = w.until(lambda s: s.processes[0].state == "held").processes[0]
        time.sleep(0.3)
        assert StackState.read(state_file(tmp_path)).processes[0].state == "held"
        again = start_service(tmp_path, "renderer", timeout=5.0)
        assert again.pid != first.pid and again.restarts == held.restarts == 0
