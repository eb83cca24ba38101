"""The planner API app: routes over a `JobStore`, metrics in a registry of the app's own.

POST /v1/jobs            enqueue a planning job (202, its id and where to poll)
GET  /v1/jobs            recent jobs (running, waiting, latest finished and failed)
GET  /v1/jobs/{id}       state, progress, error or result (with the Solution)
GET  /v1/jobs/{id}/solution   the Solution alone (409 until the job has finished)
GET  /v1/jobs/{id}/replay.gif an animated replay of the solution (409 without one;
                         services/planner/api/replays.py: drawn once, kept in Redis)
DELETE /v1/jobs/{id}     cancel: a queued job at once, a running one at its next plan
                         (200 means it ends `canceled`; 409 once it ended or is ending)
GET  /v1/queue           counts per state and the number of live workers
GET  /healthz            the process is up
GET  /readyz             Redis answers and a worker is alive (503 otherwise)
GET  /metrics            Prometheus; with the local stack, its processes' restarts too;
                         seconds per request by route (services/planner/api/timing.py)
GET  /ui                 the dashboard (services/planner/api/ui.py); / redirects there

services.api_guard guards every route but the probes and the dashboard's pages (they
hold no data) with the optional bearer token, refuses oversize bodies (413) and keeps
every error body JSON.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import FastAPI, HTTPException, Query, Response
from fastapi.concurrency import run_in_threadpool
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    generate_latest,
)
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from redis import Redis
from redis.exceptions import RedisError

from services.api_guard import guard
from services.planner import process_report
from services.planner.api import ui
from services.planner.api.replays import RendererUnavailable, ReplayParams, ReplayRefused, Replays
from services.planner.api.settings import Settings
from services.planner.api.store import JobConflict, JobNotFound, JobStore
from services.planner.api.timing import RequestTiming
from shared.schemas.jobs import JobAccepted, JobList, JobRequest, JobState, JobStatus, QueueInfo
from shared.schemas.limits import MAX_NAME
from shared.schemas.solution import Solution


class _ProcessCollector:
    """The supervisor's restart counts, read from Redis at each scrape (none: nothing)."""

    def __init__(self, connection: Redis) -> None:
        self.connection = connection

    def describe(self) -> list:
        return []  # registering must not touch Redis

    def collect(self):
        try:
            reports = process_report.read(self.connection)
        except RedisError:
            return
        restarts = CounterMetricFamily(
            "pigi_stack_process_restarts",
            "Restarts of each local-stack process by its supervisor",
            labels=["process"],
        )
        given_up = GaugeMetricFamily(
            "pigi_stack_process_given_up",
            "1 if the supervisor stopped restarting the process (it kept crashing at start)",
            labels=["process"],
        )
        for r in reports:
            restarts.add_metric([r.name], r.restarts)
            given_up.add_metric([r.name], 1.0 if r.state == "gave-up" else 0.0)
        yield restarts
        yield given_up


class Metrics:
    def __init__(self, connection: Redis) -> None:
        self.registry = CollectorRegistry()
        self.submitted = Counter(
            "pigi_planner_jobs_submitted", "Jobs accepted", ["planner"], registry=self.registry
        )
        self.refused = Counter(
            "pigi_planner_jobs_refused", "Job requests refused", ["reason"], registry=self.registry
        )
        self.jobs = Gauge(
            "pigi_planner_jobs", "Jobs on the queue by state", ["state"], registry=self.registry
        )
        self.workers = Gauge("pigi_planner_workers", "Live workers", registry=self.registry)
        self.replays = Counter(
            "pigi_planner_replays", "Replays served", ["source"], registry=self.registry
        )
        self.workers_busy = Gauge(
            "pigi_planner_workers_busy", "Live workers running a job", registry=self.registry
        )
        self.registry.register(_ProcessCollector(connection))


def _check_limits(request: JobRequest, settings: Settings) -> None:
    from services.planner.problems import PROBLEM_SETS  # imported by create_app already

    if request.problem_set is not None and request.problem_set not in PROBLEM_SETS:
        raise HTTPException(
            422,
            f"problem_set: unknown problem set {request.problem_set!r}; "
            f"choose one of {', '.join(PROBLEM_SETS)}",
        )
    o = request.options
    if o.k > settings.max_k:
        raise HTTPException(422, f"options.k {o.k} exceeds the limit max_k={settings.max_k}")
    for name in ("max_seconds", "plan_seconds"):  # the job's rq timeout is built of both
        value = getattr(o, name)
        if value is not None and value > settings.max_seconds:
            raise HTTPException(
                422,
                f"options.{name} {value} exceeds the limit max_seconds={settings.max_seconds}",
            )


def create_app(settings: Settings | None = None) -> FastAPI:
    """A planner API on the Redis at settings.redis_url (connected on first use)."""
    import services.planner.problems  # noqa: F401  (a submission's check: at start, not first use)

    settings = settings or Settings()
    connection = Redis.from_url(
        settings.redis_url,
        socket_timeout=settings.redis_timeout,
        socket_connect_timeout=settings.redis_timeout,
    )
    store = JobStore(connection, settings)
    metrics = Metrics(store.connection)
    app = FastAPI(title="pigi planner", version="1", description=__doc__)
    replays = Replays(store.connection, settings)
    app.state.settings, app.state.metrics, app.state.store = settings, metrics, store
    guard(app, settings, open_paths=ui.OPEN_PATHS, open_prefixes=ui.OPEN_PREFIXES)
    app.add_middleware(RequestTiming, registry=metrics.registry)  # outermost: all of it
    ui.add_dashboard(app)

    def redis_down(err: RedisError) -> HTTPException:
        return HTTPException(503, f"job queue unavailable (Redis at {settings.redis_url}): {err}")

    @app.get("/healthz")
    async def healthz() -> dict:
        return {"status": "ok"}

    @app.get("/readyz")
    def readyz() -> dict:
        try:
            store.connection.ping()
            info = store.info()
        except RedisError as err:
            raise redis_down(err) from None
        if info.workers == 0:
            silent = f" ({info.workers_silent} registered, none heard from lately)"
            raise HTTPException(
                503,
                f"no live worker on queue {info.queue}{silent if info.workers_silent else ''}: "
                "jobs would wait",
            )
        return {"status": "ready", "queue": info.queue, "workers": info.workers}

    @app.get("/metrics")
    def metrics_endpoint() -> Response:
        try:
            info = store.info()
        except RedisError:
            info = None
        if info is not None:
            for state in ("queued", "started", "finished", "failed", "canceled"):
                metrics.jobs.labels(state).set(getattr(info, state))
            metrics.workers.set(info.workers)
            metrics.workers_busy.set(info.workers_busy)
        return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)

    @app.post("/v1/jobs", status_code=202, response_model=JobAccepted)
    async def submit(request: JobRequest) -> JobAccepted:
        """On the event loop, as the status read: the checks and a few local Redis round
        trips (the body was parsed and validated on the loop already)."""
        try:
            _check_limits(request, settings)
        except HTTPException:
            metrics.refused.labels("limit").inc()
            raise
        try:
            if store.queue.count >= settings.max_queued:
                metrics.refused.labels("full").inc()
                raise HTTPException(
                    503, f"queue full: {settings.max_queued} jobs waiting (max_queued)"
                )
            job = store.enqueue(request)
        except RedisError as err:
            metrics.refused.labels("redis").inc()
            raise redis_down(err) from None
        metrics.submitted.labels(request.planner).inc()
        return JobAccepted(id=job.id, state=JobState.QUEUED, url=f"/v1/jobs/{job.id}")

    @app.get("/v1/jobs", response_model=JobList)
    def list_jobs(
        limit: Annotated[int | None, Query(ge=1)] = None, status: JobState | None = None
    ) -> JobList:
        try:
            jobs = store.recent(min(limit or settings.list_limit, settings.list_limit))
            return JobList(jobs=[j for j in jobs if status is None or j.state == status])
        except RedisError as err:
            raise redis_down(err) from None

    def read(job_id: str, reap: bool = True) -> JobStatus:
        try:
            return store.status(job_id, reap)
        except JobNotFound:
            raise HTTPException(404, f"no job {job_id!r} (unknown, or expired)") from None
        except RedisError as err:
            raise redis_down(err) from None

    def reap_dead() -> bool:
        try:
            return store.reap()
        except RedisError as err:
            raise redis_down(err) from None

    @app.get("/v1/jobs/{job_id}", response_model=JobStatus)
    async def job_status(job_id: str) -> JobStatus:
        """The clients' polling path, on the event loop: two or three local Redis round
        trips, no hop to the thread pool and back (under 50 polling clients the hops and
        their wait for the GIL were most of a read). For a running job the dead workers'
        jobs are reaped in the pool (`JobStore.reap`), and the job read again if any was."""
        status = read(job_id, reap=False)
        if status.state == JobState.STARTED and await run_in_threadpool(reap_dead):
            status = read(job_id, reap=False)  # its worker may have been the dead one
        return status

    def not_finished(status: JobStatus) -> HTTPException:
        detail = f"job {status.id} is {status.state.value}"
        if status.error:
            detail += f": {status.error}"
        return HTTPException(409, detail)

    @app.get("/v1/jobs/{job_id}/solution", response_model=Solution)
    def job_solution(job_id: str) -> Solution:
        status = read(job_id)
        if status.result is None:
            raise not_finished(status)
        return status.result.solution

    @app.get(
        "/v1/jobs/{job_id}/replay.gif",
        response_class=Response,
        responses={200: {"content": {"image/gif": {}}, "description": "an animated GIF"}},
    )
    def job_replay(
        job_id: str,
        fps: Annotated[float, Query(gt=0, le=50)] = 10.0,
        seconds: Annotated[float, Query(gt=0, le=600)] = 10.0,
        width: Annotated[int | None, Query(ge=8, le=4096)] = None,
        height: Annotated[int | None, Query(ge=8, le=4096)] = None,
        camera: Annotated[str | None, Query(max_length=MAX_NAME)] = None,
    ) -> Response:
        status = read(job_id)
        if status.result is None:
            raise not_finished(status)
        if not status.result.success:
            raise HTTPException(
                409, f"job {job_id} finished without a solution (the planner did not succeed)"
            )
        params = ReplayParams(fps=fps, seconds=seconds, width=width, height=height, camera=camera)
        try:
            gif, cached = replays.gif(status.result.solution, params)
        except ReplayRefused as err:
            raise HTTPException(422, str(err)) from None
        except RendererUnavailable as err:
            raise HTTPException(503, str(err)) from None
        except RedisError as err:
            raise redis_down(err) from None
        metrics.replays.labels("cached" if cached else "drawn").inc()
        headers = {
            "x-replay-cache": "hit" if cached else "miss",
            "cache-control": "private, max-age=3600",
        }
        return Response(gif, media_type="image/gif", headers=headers)

    @app.delete("/v1/jobs/{job_id}", response_model=JobStatus)
    def cancel(job_id: str) -> JobStatus:
        try:
            return store.cancel(job_id)
        except JobNotFound:
            raise HTTPException(404, f"no job {job_id!r} (unknown, or expired)") from None
        except JobConflict as err:
            raise HTTPException(409, str(err)) from None
        except RedisError as err:
            raise redis_down(err) from None

    @app.get("/v1/queue", response_model=QueueInfo)
    def queue_info() -> QueueInfo:
        try:
            return store.info()
        except RedisError as err:
            raise redis_down(err) from None

    return app
