"""Jobs on Redis, as the API sees them: enqueue, read back as `JobStatus`, cancel, count.

rq owns the lifecycle; this module translates it to the wire schemas and runs the
StartedJobRegistry cleanup before reading, so that a job whose worker died (no heartbeat
within its TTL, see services.planner.worker) is queued again while it has retries left,
then reported `failed` with "worker died", rather than `started` forever. Each failed
attempt's reason is in the job's meta (services.planner.jobs.record_failure).

Cancel (services.planner.cancel): the mark is set first, atomically against the job's own
end; a queued job is then taken off the queue if no worker took it yet (LREM is the test),
else its worker sees the mark as the job starts.
"""

from __future__ import annotations

import math
import re
from datetime import datetime, timedelta

from redis import Redis
from rq import Callback, Queue, Retry, Worker
from rq.exceptions import NoSuchJobError
from rq.job import Job
from rq.registry import (
    CanceledJobRegistry,
    FailedJobRegistry,
    FinishedJobRegistry,
    StartedJobRegistry,
)
from rq.serializers import JSONSerializer
from rq.timeouts import TimerDeathPenalty
from rq.utils import now

from services.planner.api.settings import Settings
from services.planner.cancel import cancel_is_requested, request_cancel, was_canceled
from services.planner.jobs import FAILURE_CALLBACK, FAILURES, JOB_FUNCTION, died_reason
from shared.schemas.jobs import (
    FailedAttempt,
    JobProgress,
    JobRequest,
    JobResult,
    JobState,
    JobStatus,
    QueueInfo,
)

# What rq accepts as a job id (rq.job.JOB_ID_PATTERN, ':' being its execution separator);
# anything else names no job, and rq would raise ValueError on it.
JOB_ID = re.compile(r"[A-Za-z0-9_-]{1,128}")


ENDED = frozenset(s.value for s in JobState if s.done)


class JobNotFound(KeyError):
    pass


class JobConflict(RuntimeError):
    """The operation does not fit the job's state (cancel a finished job, solution too early)."""


def _iso(when: datetime | None) -> str | None:
    return when.isoformat() if when is not None else None


def error_line(job: Job) -> str | None:
    """One line saying why a failed job failed: its last failed attempt's reason, else
    (a job enqueued without our failure callback) the end of rq's record."""
    failures = job.meta.get(FAILURES)
    if failures:
        return FailedAttempt.model_validate(failures[-1]).reason
    latest = job.latest_result()
    text = (latest.exc_string if latest is not None else None) or ""
    if "AbandonedJobError" in text:
        return died_reason(job.worker_name)
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    if not lines:
        return "failed (no reason recorded)"
    return lines[-1][:500]


class JobStore:
    def __init__(self, connection: Redis, settings: Settings) -> None:
        self.connection = connection
        self.settings = settings
        self.queue = Queue(settings.queue, connection=connection, serializer=JSONSerializer)

    def _started(self) -> StartedJobRegistry:
        # The cleanup runs the failure callback under a death penalty; rq's default (SIGALRM)
        # works only in a main thread, and the API reads in its thread pool.
        return StartedJobRegistry(
            self.queue.name,
            connection=self.connection,
            serializer=JSONSerializer,
            death_penalty_class=TimerDeathPenalty,
        )

    def reap(self) -> bool:
        """Retry, or fail, the jobs of dead workers (their heartbeat TTL ran out); whether
        there were any. One read when there are none (the cleanup itself takes a lock
        and reads again: four round trips, on every read of a running job)."""
        started = self._started()
        if not started.get_expired_job_ids():
            return False
        started.cleanup()
        return True

    def job_timeout(self, request: JobRequest) -> int:
        """Seconds rq lets the job run: its planning cap, one plan's refinement past it
        (the cap is checked between plans), and the margin."""
        o = request.options
        cap = o.max_seconds or self.settings.max_seconds
        return math.ceil(cap + o.plan_seconds + self.settings.job_timeout_margin)

    def enqueue(self, request: JobRequest) -> Job:
        s = self.settings
        payload = {
            "request": request.model_dump(mode="json", exclude_none=True),
            "max_seconds": request.options.max_seconds or s.max_seconds,
            "scorer_url": s.scorer_url,
            "scorer_timeout": s.scorer_timeout,
            "scorer_retries": s.scorer_retries,
        }
        retries = request.options.retries
        retries = s.retries if retries is None else retries
        return self.queue.enqueue(
            JOB_FUNCTION,
            payload,
            job_timeout=self.job_timeout(request),
            result_ttl=s.result_ttl,
            failure_ttl=s.failure_ttl,
            meta={"progress": JobProgress().model_dump(mode="json")},
            retry=Retry(max=retries) if retries else None,
            on_failure=Callback(FAILURE_CALLBACK, timeout=30),
        )

    def fetch(self, job_id: str) -> Job:
        if not JOB_ID.fullmatch(job_id):
            raise JobNotFound(job_id)
        try:
            return Job.fetch(job_id, connection=self.connection, serializer=JSONSerializer)
        except NoSuchJobError:
            raise JobNotFound(job_id) from None

    def status(self, job_id: str, reap: bool = True) -> JobStatus:
        job = self.fetch(job_id)
        reaped = reap and job.get_status(refresh=False) == "started" and self.reap()
        return self.describe(job, refresh=reaped)  # just fetched: read again only if reaped

    def describe(self, job: Job, refresh: bool = True) -> JobStatus:
        """The job's status; `refresh` False when `job` was fetched just now."""
        if refresh:
            job.refresh()
        state = JobState(job.get_status(refresh=False))
        error = error_line(job) if state == JobState.FAILED else None
        cancel_requested = cancel_is_requested(self.connection, job.id)
        if state == JobState.FAILED and was_canceled(job):
            state = JobState.CANCELED  # stopped by its worker on request, while running
        request = None
        if job.args and isinstance(job.args[0], dict) and "request" in job.args[0]:
            request = JobRequest.model_validate(job.args[0]["request"])
        progress = JobProgress.model_validate(job.meta.get("progress") or {})
        if state == JobState.QUEUED:
            progress.stage = "queued"
        result = None
        if state == JobState.FINISHED:
            value = job.return_value()
            if value is not None:
                result = JobResult.model_validate(value)
        queue_seconds = None
        if job.enqueued_at and job.started_at and job.started_at >= job.enqueued_at:
            queue_seconds = (job.started_at - job.enqueued_at).total_seconds()
        failures = [FailedAttempt.model_validate(f) for f in job.meta.get(FAILURES) or []]
        last_failed = state in (JobState.FAILED, JobState.CANCELED) and bool(failures)
        attempt = len(failures) if last_failed else len(failures) + 1
        return JobStatus(
            id=job.id,
            state=state,
            request=request,
            enqueued_at=_iso(job.enqueued_at),
            started_at=_iso(job.started_at),
            ended_at=_iso(job.ended_at),
            queue_seconds=queue_seconds,
            progress=progress,
            error=error,
            cancel_requested=cancel_requested and not state.done,
            attempt=attempt,
            retries_left=0 if state.done else job.retries_left or 0,
            failed_attempts=failures,
            result=result,
        )

    def cancel(self, job_id: str) -> JobStatus:
        """Cancel the job: its status afterwards. A queued job leaves the queue at once; a
        running one (or one a worker is just taking) stops at its next check. Either way
        it ends `canceled`. JobConflict if it ended, or is ending, on its own."""
        job = self.fetch(job_id)
        status = job.get_status()
        if status in ENDED:
            state = self.describe(job, refresh=False).state  # canceled, not rq's "failed"
            raise JobConflict(
                f"job {job_id} is {state.value}; only queued or running jobs can be canceled"
            )
        if not request_cancel(self.connection, job_id, self.settings.failure_ttl):
            raise JobConflict(f"job {job_id} is ending on its own; too late to cancel it")
        # LREM is the test: 1, no worker took it (and none will); 0, one has it and will
        # see the mark as the job starts.
        if status != "started" and self.connection.lrem(self.queue.key, 0, job_id):
            job.cancel()
        return self.describe(job)

    def recent(self, limit: int) -> list[JobStatus]:
        """Running, then waiting, then the latest failed (those canceled while running
        among them), finished and canceled (while waiting) jobs."""
        self.reap()
        ids: list[str] = []
        ids += self._started().get_job_ids()
        ids += self.queue.get_job_ids()
        for registry in (FailedJobRegistry, FinishedJobRegistry, CanceledJobRegistry):
            reg = registry(self.queue.name, connection=self.connection, serializer=JSONSerializer)
            ids += reg.get_job_ids(-limit, -1)[::-1]  # newest first
        out = []
        for job_id in dict.fromkeys(ids):
            if len(out) >= limit:
                break
            try:
                out.append(self.describe(self.fetch(job_id), refresh=False))
            except JobNotFound:  # expired between listing and reading
                continue
        return out

    def _canceled_while_running(self, failed_ids: list[str]) -> int:
        """Of the failed registry's jobs, those that stopped on request (rq records the stop
        as a failure; `describe` reports them `canceled`): one round trip for all."""
        jobs = Job.fetch_many(failed_ids, connection=self.connection, serializer=JSONSerializer)
        return sum(job is not None and was_canceled(job) for job in jobs)

    def info(self) -> QueueInfo:
        self.reap()
        name, conn = self.queue.name, self.connection
        heard_since = now() - timedelta(seconds=self.settings.worker_alive_seconds)
        registered = Worker.all(queue=self.queue)
        alive = [w for w in registered if w.last_heartbeat and w.last_heartbeat >= heard_since]
        failed = FailedJobRegistry(name, connection=conn, serializer=JSONSerializer).get_job_ids()
        stopped = self._canceled_while_running(failed)
        return QueueInfo(
            queue=name,
            queued=self.queue.count,
            started=self._started().count,
            finished=FinishedJobRegistry(name, connection=conn).count,
            failed=len(failed) - stopped,
            canceled=CanceledJobRegistry(name, connection=conn).count + stopped,
            workers=len(alive),
            workers_busy=sum(w.get_state() == "busy" for w in alive),
            workers_silent=len(registered) - len(alive),
        )
