"""The planning job the workers run: `run_plan(payload) -> dict`.

Jobs cross the queue as JSON (rq's JSONSerializer), so the payload is a plain dict:
`{"request": JobRequest as JSON, "max_seconds": float (the cap when the request sets
none), "scorer_url": str | None, "scorer_timeout": float, "scorer_retries": int}` and the
return value is a `JobResult` as JSON. The API fills in the cap and the scorer URL from
its settings so a job is self-contained: any worker can run it. Before each task plan the
job checks whether it was asked to stop (services.planner.cancel).

Progress goes to the rq job's `meta["progress"]` (a `JobProgress`, with the last finished
task plan's `PlanAttempt`), saved as each task plan starts and ends, so `GET /v1/jobs/{id}`
shows what the worker is doing.
"""

from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING, Any

from shared.schemas import Problem, TaskPlan
from shared.schemas.jobs import JobProgress, JobRequest, JobResult
from shared.schemas.outcome import PlannerName
from shared.schemas.solution import PlanAttempt

if TYPE_CHECKING:
    from services.planner.batch_sorted import PlannerConfig

JOB_FUNCTION = "services.planner.jobs.run_plan"  # rq enqueues by import path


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
    """Writes progress into the current rq job's meta; a no-op outside a worker."""

    def __init__(self) -> None:
        from rq import get_current_job

        self.job = get_current_job()
        self.progress = JobProgress(
            stage="problem",
            worker=self.job.worker_name if self.job is not None else None,
        )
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
        from services.planner.cancel import JobCanceled, cancel_is_requested, mark_canceled

        if self.job is not None and cancel_is_requested(self.job.connection, self.job.id):
            mark_canceled(self.job)  # the API reads this mark, not the exception's text
            done = self.progress.attempts_done
            raise JobCanceled(f"canceled on request while running, after {done} task plans")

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
    )


def run_plan(payload: dict[str, Any]) -> dict[str, Any]:
    """Generate (or read) the problem, plan it, and return a `JobResult` as JSON.

    Raises on a bad request (unknown problem set, sampling failure): rq records the
    exception and the job ends `failed` with that message.
    """
    from services.planner.batch_sorted import plan
    from services.planner.problems import generate_problem

    start = time.perf_counter()
    request = JobRequest.model_validate(payload["request"])
    reporter = _Reporter()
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
