"""The planning job the workers run: `run_plan(payload) -> dict`.

Jobs cross the queue as JSON (rq's JSONSerializer), so the payload is a plain dict:
`{"request": JobRequest as JSON, "max_seconds": float (the cap when the request sets
none), "scorer_url": str | None, "scorer_timeout": float, "scorer_retries": int}` and the
return value is a `JobResult` as JSON. The API fills in the cap and the scorer URL from
its settings so a job is self-contained: any worker can run it. As it starts, before each
task plan and as it ends, the job checks whether it was asked to stop
(services.planner.cancel).

`record_failure` is the jobs' rq failure callback: every failed attempt (an exception, or
a worker that died while running it) is recorded in the job's meta with its reason.

Progress goes to the rq job's `meta["progress"]` (a `JobProgress`, with the last finished
task plan's `PlanAttempt`), saved as each task plan starts and ends, so `GET /v1/jobs/{id}`
shows what the worker is doing.
"""

from __future__ import annotations

import os
import time
import traceback
from typing import TYPE_CHECKING, Any

from shared.schemas import Problem, TaskPlan
from shared.schemas.jobs import FailedAttempt, JobProgress, JobRequest, JobResult
from shared.schemas.outcome import PlannerName
from shared.schemas.solution import PlanAttempt, Solution

if TYPE_CHECKING:
    from redis import Redis
    from rq.job import Job

    from services.planner.batch_sorted import PlannerConfig

JOB_FUNCTION = "services.planner.jobs.run_plan"  # rq enqueues by import path
FAILURE_CALLBACK = "services.planner.jobs.record_failure"
FAILURES = "failures"  # the rq meta key: failed attempts, oldest first (FailedAttempt)


class _NoScorer:
    """A `pigi` job with no scorer configured: the planner falls back, flagged."""

    name = "pigi"

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]:
        from services.planner.remote_scorer import ScorerUnavailable

        raise ScorerUnavailable("no scorer service configured for this planner service")


class _OracleFor:
    """The oracle scorer over the labels a job carries for its own problem."""

    name = "oracle"

    def __init__(self, labels: dict[str, float]) -> None:
        self.labels = labels

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]:
        from services.planner.scoring import OracleScorer, problem_key

        return OracleScorer({problem_key(problem): self.labels}).score(problem, plans)


def _scorer(request: JobRequest, payload: dict[str, Any]):
    from services.planner.scoring import BaselineScorer

    if request.planner in (PlannerName.BASELINE, PlannerName.BASELINE_PAPER):
        return BaselineScorer(name=request.planner.value)
    if request.planner == PlannerName.ORACLE:
        return _OracleFor(request.labels or {})
    url = payload.get("scorer_url")
    if not url:
        return _NoScorer()
    from services.planner.remote_scorer import HttpScorer

    return HttpScorer(
        url,
        timeout=float(payload.get("scorer_timeout", 30.0)),
        retries=int(payload.get("scorer_retries", 2)),
    )


class _Reporter:
    """Writes progress into the current rq job's meta and answers cancels; outside a worker
    (no rq job) it only keeps the progress."""

    def __init__(self) -> None:
        from rq import get_current_job

        self.job = get_current_job()
        self.progress = JobProgress(
            stage="problem",
            worker=self.job.worker_name if self.job is not None else None,
        )

    def begin(self) -> None:
        """The attempt starts: a job canceled while it was being taken stops here."""
        from services.planner.cancel import reopen

        if self.job is not None:
            reopen(self.job.connection, self.job.id)
        self.check_cancel()
        self.save()

    def save(self) -> None:
        if self.job is None:
            return
        self.job.meta["progress"] = self.progress.model_dump(mode="json")
        self.job.save_meta()

    def started(self, i: int, score: float, task_plan: TaskPlan) -> None:
        self.check_cancel()
        p = self.progress
        p.stage, p.attempts_started = "planning", i
        p.current_plan, p.current_score = task_plan.skeleton, score
        self.save()

    def check_cancel(self) -> None:
        from services.planner.cancel import cancel_is_requested

        if self.job is not None and cancel_is_requested(self.job.connection, self.job.id):
            self.stop()

    def close(self, error: Exception | None = None) -> None:
        """The attempt ends (with its result, or raising `error`): from now on a cancel is
        refused, unless one came first, and then the job stops as canceled instead."""
        from services.planner.cancel import close

        if self.job is None:
            return
        ttl = max(self.job.result_ttl or 0, self.job.failure_ttl or 0, 3600)
        if not close(self.job.connection, self.job.id, ttl):
            self.stop(error)

    def stop(self, error: Exception | None = None) -> None:
        from services.planner.cancel import JobCanceled, mark_canceled

        mark_canceled(self.job)  # the API reads this mark, not the exception's text
        done = self.progress.attempts_done
        raise JobCanceled(f"canceled on request while running, after {done} task plans") from error

    def finished(self, record: PlanAttempt) -> None:
        p = self.progress
        p.attempts_done += 1
        p.last_attempt = record
        self.save()


def planner_config(request: JobRequest, payload: dict[str, Any]) -> PlannerConfig:
    """The job's options as the planner's config; the payload's cap when the request has none."""
    from services.planner.batch_sorted import PlannerConfig

    o = request.options
    return PlannerConfig.from_options(
        planner=request.planner,
        k=o.k,
        plan_seconds=o.plan_seconds,
        plan_attempts=o.plan_attempts,
        threshold=o.threshold,
        max_seconds=o.max_seconds or payload.get("max_seconds"),
        seed=o.refine_seed,
        precheck=o.precheck,
        demote=o.demote,
        first_draws=o.first_draws,
        early_retries=o.early_retries,
    )


def _plan(request: JobRequest, payload: dict[str, Any], reporter: _Reporter) -> Solution:
    from services.planner.batch_sorted import plan
    from services.planner.problems import generate_problem

    if request.problem is not None:
        problem = request.problem
    else:
        problem = generate_problem(request.problem_set, request.seed)
    config = planner_config(request, payload)
    scorer = _scorer(request, payload)
    reporter.progress.stage = "planning"
    reporter.save()
    try:
        solution = plan(
            problem, scorer, config, on_attempt=reporter.finished, on_start=reporter.started
        )
    finally:
        if hasattr(scorer, "close"):
            scorer.close()
    reporter.progress.stage = "done"
    reporter.progress.current_plan = None
    reporter.save()
    return solution


def run_plan(payload: dict[str, Any]) -> dict[str, Any]:
    """Generate (or read) the problem, plan it, and return a `JobResult` as JSON.

    Raises on a bad request (unknown problem set, sampling failure): rq records the
    exception and the job ends `failed` with that message.
    """
    from services.planner.cancel import JobCanceled

    start = time.perf_counter()
    request = JobRequest.model_validate(payload["request"])
    reporter = _Reporter()
    reporter.begin()
    try:
        solution = _plan(request, payload, reporter)
    except JobCanceled:
        raise
    except Exception as err:
        reporter.close(err)  # canceled first: JobCanceled, from err
        raise
    reporter.close()
    s = solution.statistics
    result = JobResult(
        success=s.success,
        scorer_unavailable=s.scorer_unavailable,
        planner=solution.planner,
        plan=solution.plan.skeleton if solution.plan is not None else None,
        attempts=len(s.attempts),
        total_seconds=s.total_seconds,
        job_seconds=time.perf_counter() - start,
        worker=reporter.progress.worker or os.environ.get("RQ_WORKER_ID"),
        solution=solution,
    )
    return result.model_dump(mode="json")


def died_reason(worker: str | None) -> str:
    who = f"worker {worker}" if worker else "its worker"
    return f"worker died: {who} stopped sending heartbeats while running the job"


def record_failure(job: Job, connection: Redis, exc_type, exc_value, tb) -> None:
    """rq's failure callback (FAILURE_CALLBACK): append the failed attempt to the job's meta.

    rq calls it in the worker when the job raises, and in the StartedJobRegistry cleanup
    (the API's or a worker's) for a job whose worker died (`AbandonedJobError`), before it
    retries the job or records it failed. A job whose cancel was requested and whose
    worker died is not run again: it ends `canceled`, as its DELETE answered.
    """
    from rq.exceptions import AbandonedJobError
    from rq.utils import now

    from services.planner.cancel import CANCELED, cancel_is_requested

    died = isinstance(exc_type, type) and issubclass(exc_type, AbandonedJobError)
    if died:
        reason = died_reason(job.worker_name)
    else:
        reason = traceback.format_exception_only(exc_type, exc_value)[-1].strip()[:500]
    failures = list(job.meta.get(FAILURES) or [])
    failures.append(
        FailedAttempt(
            attempt=len(failures) + 1,
            reason=reason,
            worker=job.worker_name,
            ended_at=now().isoformat(),
        ).model_dump(mode="json")
    )
    job.meta[FAILURES] = failures
    if died and cancel_is_requested(connection, job.id):
        job.meta[CANCELED] = True
        job.retries_left = 0  # read by the cleanup right after this callback
    job.save_meta()
