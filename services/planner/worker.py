"""Planner workers: rq workers that run `services.planner.jobs.run_plan`.

`run_worker(redis_url, queues)` blocks, taking jobs until stopped (SIGTERM/SIGINT: warm
shutdown, the current job finishes) or, with `burst=True`, until the queues are empty.

Why a worker of our own (`PlannerWorker`) rather than rq's default forking one:

* The job runs in the worker process itself (no fork per job). Planning loads pybullet,
  OMPL and maybe torch; one process per worker keeps that loaded between jobs, and a
  killed worker takes its job down with it instead of leaving an orphaned work horse
  (rq's horse runs in its own process group) that nobody is watching.
* A thread sends heartbeats while the job runs, with a short TTL (`heartbeat_interval`
  + `heartbeat_grace`, default 2 + 8 s). rq's own is interval + 60 s. When a worker dies
  (SIGKILL, OOM, a lost container), its entry in the StartedJobRegistry expires within
  seconds, and the registry cleanup (the API runs it when jobs are read, workers every
  `maintenance_interval`) marks the job `failed` with an AbandonedJobError: the API
  reports that as "worker died". A job enqueued with retries left (the API's `retries`)
  is queued again instead, once per retry; an exception is never retried (a bug or a bad
  request would only fail again).
* The worker's own registration lives `worker_ttl` + 60 s, and an idle worker heartbeats
  every `worker_ttl` - 15 s (rq's dequeue timeout): `WORKER_TTL` makes that 5 s, so the
  API can tell a live worker (heard from within seconds) from a dead one. A worker whose
  registration vanished (Redis restarted without persistence) registers again.
"""

from __future__ import annotations

import atexit
import logging
import os
import shutil
import socket
import sys
import tempfile
import threading
import uuid
from collections.abc import Sequence

from redis import Redis
from rq import Queue, SimpleWorker
from rq.job import Job
from rq.serializers import JSONSerializer
from rq.worker import WorkerStatus

DEFAULT_QUEUE = "planner"
HEARTBEAT_INTERVAL = 2
HEARTBEAT_GRACE = 8
WORKER_TTL = 20  # an idle worker heartbeats every WORKER_TTL - 15 s

log = logging.getLogger(__name__)


class PlannerWorker(SimpleWorker):
    """An in-process rq worker whose running jobs heartbeat from a thread, with a short TTL."""

    heartbeat_grace = HEARTBEAT_GRACE

    def unsubscribe(self) -> None:
        """Leave the command channel without waiting forever on rq's pub/sub thread.

        rq's own teardown stops that thread with an unbounded join, and with redis-py 8 the
        thread can sit in a blocking read that never returns (rq issue 1613), so a burst
        worker never finishes. The thread is a daemon: bound the wait and move on.
        """
        if self.pubsub_thread:
            self.pubsub.unsubscribe()
            self.pubsub_thread.stop(timeout=1)

    def register_birth(self) -> None:
        super().register_birth()
        self._registered = True

    def heartbeat(self, timeout: int | None = None, pipeline=None) -> None:
        if (
            pipeline is None
            and getattr(self, "_registered", False)
            and not self.connection.exists(self.key)
        ):
            log.warning("worker %s: registration lost (Redis restarted?); registering", self.name)
            super().register_birth()
        super().heartbeat(timeout, pipeline)

    def handle_job_failure(
        self, job: Job, queue: Queue, started_job_registry=None, exc_string="", execution=None
    ) -> None:
        job.retries_left = 0  # retries are for a worker that died (the registry cleanup)
        super().handle_job_failure(job, queue, started_job_registry, exc_string, execution)

    def get_heartbeat_ttl(self, job: Job, working_time: float = 0.0) -> int:
        return int(self.job_monitoring_interval + self.heartbeat_grace)

    def execute_job(self, job: Job, queue: Queue) -> None:
        execution = self.prepare_execution(job)
        stop = threading.Event()
        beat = threading.Thread(
            target=self._beat, args=(job, execution, stop), name="heartbeat", daemon=True
        )
        beat.start()
        try:
            self.perform_job(job, queue, execution)
        finally:
            stop.set()
            beat.join()
        self.set_state(WorkerStatus.IDLE)

    def _beat(self, job: Job, execution, stop: threading.Event) -> None:
        while not stop.wait(self.job_monitoring_interval):
            try:
                self.maintain_heartbeats(job, execution)
            except Exception:  # a Redis blip: the next beat retries; the TTL leaves room
                log.exception("heartbeat for job %s failed", job.id)


def connect(redis_url: str) -> Redis:
    return Redis.from_url(redis_url)


def queues_for(connection: Redis, names: Sequence[str]) -> list[Queue]:
    return [Queue(n, connection=connection, serializer=JSONSerializer) for n in names]


def make_worker(
    redis_url: str,
    queues: Sequence[str] = (DEFAULT_QUEUE,),
    name: str | None = None,
    heartbeat_interval: int = HEARTBEAT_INTERVAL,
    heartbeat_grace: int = HEARTBEAT_GRACE,
    maintenance_interval: int = 30,
    worker_ttl: int = WORKER_TTL,
) -> PlannerWorker:
    connection = connect(redis_url)
    worker = PlannerWorker(
        queues_for(connection, queues),
        connection=connection,
        serializer=JSONSerializer,
        name=name or f"planner-{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:4]}",
        job_monitoring_interval=heartbeat_interval,
        maintenance_interval=maintenance_interval,
        worker_ttl=worker_ttl,
    )
    worker.heartbeat_grace = heartbeat_grace
    return worker


def run_worker(
    redis_url: str,
    queues: Sequence[str] = (DEFAULT_QUEUE,),
    burst: bool = False,
    name: str | None = None,
    heartbeat_interval: int = HEARTBEAT_INTERVAL,
    heartbeat_grace: int = HEARTBEAT_GRACE,
) -> bool:
    """Run one worker until stopped (or, with `burst`, until the queues are empty).

    Returns whether any job was run (rq's `work()` result).

    The process moves into a private working directory first: the K* task planner
    writes `found_plans/` into the current directory, and workers (or anything else
    planning) sharing one directory would race on it.
    """
    sys.path.insert(0, os.getcwd())  # still import the project from where we started
    private = tempfile.mkdtemp(prefix="pigi-worker-")
    atexit.register(shutil.rmtree, private, ignore_errors=True)
    os.chdir(private)
    worker = make_worker(
        redis_url,
        queues,
        name=name,
        heartbeat_interval=heartbeat_interval,
        heartbeat_grace=heartbeat_grace,
    )
    return worker.work(burst=burst, logging_level="WARNING", with_scheduler=False)
