"""The stack's Redis keeps its jobs across a restart with persistence, and loses them
without (so the first test would fail if persistence were off)."""

from __future__ import annotations

from redis import Redis
from rq import Queue
from rq.serializers import JSONSerializer

from services.stack.redis_server import redis_command, start_redis
from services.stack.stack import free_port


def _restart_with_jobs(tmp_path, persist: bool) -> int:
    """Enqueue three jobs, stop Redis (SIGTERM), start it again on its directory: how many
    jobs are still queued."""
    port = free_port()
    url = f"redis://127.0.0.1:{port}/0"
    proc = start_redis(port, tmp_path, persist=persist)
    try:
        queue = Queue("p", connection=Redis.from_url(url), serializer=JSONSerializer)
        for seed in range(3):
            queue.enqueue("services.planner.jobs.run_plan", {"seed": seed})
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    proc = start_redis(port, tmp_path, persist=persist)
    try:
        queue = Queue("p", connection=Redis.from_url(url), serializer=JSONSerializer)
        if queue.count:
            assert list(queue.jobs[0].args) == [{"seed": 0}]
        return queue.count
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_with_persistence_queued_jobs_survive_a_restart(tmp_path):
    assert _restart_with_jobs(tmp_path, persist=True) == 3
    assert (tmp_path / "appendonly.aof").exists()


def test_without_persistence_a_restart_loses_them(tmp_path):
    assert _restart_with_jobs(tmp_path, persist=False) == 0


def test_the_command_turns_the_append_only_file_on_or_off():
    on = redis_command(1, "/d")
    assert on[on.index("--appendonly") + 1] == "yes"
    assert on[on.index("--appendfsync") + 1] == "everysec"
    off = redis_command(1, "/d", persist=False)
    assert off[off.index("--appendonly") + 1] == "no" and "--appendfsync" not in off
