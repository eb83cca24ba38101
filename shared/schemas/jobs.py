"""Wire schemas of the planner service's job API (`/v1/jobs`).

Shared so clients (the CLI, the bench, other services) can submit planning jobs and read
their status without importing planner internals. A job names a problem (inline, or a
problem set and seed to generate), a planner and its options; its status carries the
rq lifecycle state, live progress, and once finished the Solution.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, model_validator

from shared.schemas.limits import (
    MAX_ATTEMPTS,
    MAX_JOB_SECONDS,
    MAX_K,
    MAX_NAME,
    MAX_PLAN_TEXT,
    MAX_PLANS,
    MAX_RETRIES,
    MAX_SEED,
)
from shared.schemas.outcome import PlannerName
from shared.schemas.problem import Problem
from shared.schemas.solution import PlanAttempt, Solution


class PlanOptions(BaseModel):
    """The planner's knobs a request may set (defaults match `pigi plan`), and how often the
    service may run the job again. Every number is bounded here (the API's settings bound
    `k`, `max_seconds` and `plan_seconds` lower)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    k: int = Field(100, ge=1, le=MAX_K)
    # refinement time cap per task plan
    plan_seconds: float = Field(20.0, gt=0, le=MAX_JOB_SECONDS)
    # refinement sample budget per task plan
    plan_attempts: int = Field(30, ge=1, le=MAX_ATTEMPTS)
    max_seconds: float | None = Field(None, gt=0, le=MAX_JOB_SECONDS)  # overall cap for the job
    threshold: float = Field(0.5, ge=0.0, le=1.0)
    refine_seed: int = Field(0, ge=0, le=MAX_SEED)
    precheck: bool | None = None  # the opening precheck; None: the planner's default
    demote: bool | None = None  # plans that would meet a failure again later; None: default
    # draws a plan's search makes in one turn (a plan not refined in them goes on later
    # from where its search stopped); None: the whole budget at once
    first_draws: int | None = Field(None, ge=1, le=MAX_ATTEMPTS)
    # with a scorer whose scores are odds (pigi, oracle): a plan that failed in sampling is
    # tried again once its odds after the failure beat the next plan's score (on by default)
    early_retries: bool = True
    # more attempts if the job's worker dies while running it (never after an exception);
    # None: the service's `retries` setting
    retries: int | None = Field(None, ge=0, le=MAX_RETRIES)


Label = Annotated[float, Field(ge=0.0, le=1.0)]


class JobRequest(BaseModel):
    """Exactly one of `problem` and (`problem_set`, `seed`)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    problem: Problem | None = None
    problem_set: str | None = Field(None, max_length=MAX_NAME)
    seed: int | None = Field(None, ge=0, le=MAX_SEED)
    planner: PlannerName = PlannerName.BASELINE
    # oracle: the feasibility labels of this problem's plans, {skeleton: 1 or 0}
    labels: dict[Annotated[str, Field(max_length=MAX_PLAN_TEXT)], Label] | None = Field(
        None, max_length=MAX_PLANS
    )
    options: PlanOptions = Field(default_factory=PlanOptions)

    @model_validator(mode="after")
    def _check(self) -> JobRequest:
        named = self.problem_set is not None or self.seed is not None
        if self.problem is not None and named:
            raise ValueError("give either `problem` or `problem_set` and `seed`, not both")
        if self.problem is None and (self.problem_set is None or self.seed is None):
            raise ValueError("give `problem`, or both `problem_set` and `seed`")
        if (self.planner == PlannerName.ORACLE) != (self.labels is not None):
            raise ValueError("`labels` are given with, and only with, the `oracle` planner")
        return self

    def describe(self) -> str:
        if self.problem is not None:
            return f"{self.problem.problem_set} seed {self.problem.seed} (inline)"
        return f"{self.problem_set} seed {self.seed}"


class JobState(StrEnum):
    """rq's job states, as the API reports them."""

    QUEUED = "queued"
    STARTED = "started"
    FINISHED = "finished"
    FAILED = "failed"
    CANCELED = "canceled"
    STOPPED = "stopped"
    DEFERRED = "deferred"
    SCHEDULED = "scheduled"

    @property
    def done(self) -> bool:
        return self in (JobState.FINISHED, JobState.FAILED, JobState.CANCELED, JobState.STOPPED)


class JobProgress(BaseModel):
    """What the worker reported so far (updated as each task plan starts and ends)."""

    stage: str = "queued"  # queued, problem, planning, done
    attempts_started: int = 0
    attempts_done: int = 0
    current_plan: str | None = None
    current_score: float | None = None
    last_attempt: PlanAttempt | None = None  # how the latest finished task plan ended
    worker: str | None = None


class FailedAttempt(BaseModel):
    """One attempt of a job that did not end well, and why (one line)."""

    attempt: int  # 1 for the first
    reason: str  # "worker died: ...", the exception's line, "... canceled on request ..."
    worker: str | None = None
    ended_at: str | None = None  # ISO 8601, UTC; when the failure was recorded


class JobResult(BaseModel):
    """A finished job: the Solution and the numbers a dashboard wants without parsing it."""

    success: bool
    scorer_unavailable: bool
    planner: str
    plan: str | None
    attempts: int
    total_seconds: float  # the planner's own total (task planning, scoring, refinement)
    job_seconds: float  # wall time inside the worker, problem generation included
    worker: str | None = None
    solution: Solution


class JobAccepted(BaseModel):
    id: str
    state: JobState
    url: str  # where to poll: GET {url}


class JobStatus(BaseModel):
    id: str
    state: JobState
    request: JobRequest | None = None
    enqueued_at: str | None = None  # ISO 8601, UTC
    started_at: str | None = None
    ended_at: str | None = None
    queue_seconds: float | None = None  # enqueued -> started
    progress: JobProgress = Field(default_factory=JobProgress)
    error: str | None = None  # one line, for a failed job ("worker died ...", the exception)
    # DELETE asked the job to stop and it has not yet: it will end `canceled`
    cancel_requested: bool = False
    attempt: int = 1  # the attempt running, waiting or last made
    retries_left: int = 0  # attempts more if a worker dies while running this one
    failed_attempts: list[FailedAttempt] = Field(default_factory=list)  # oldest first
    result: JobResult | None = None


class JobList(BaseModel):
    jobs: list[JobStatus]


class QueueInfo(BaseModel):
    queue: str
    queued: int
    started: int
    finished: int
    failed: int  # ended with an error (not those canceled while running)
    workers: int  # alive: heard from within the service's `worker_alive_seconds`
    workers_busy: int = 0  # of those, running a job
    workers_silent: int = 0  # registered but not heard from lately: dead, or cut off
    canceled: int = 0  # on request: while waiting, or stopped while running
