"""A small client of the planner service (and the scorer, and the renderer's replay), over httpx.

    client = PlannerClient("http://127.0.0.1:8002")
    job = client.submit(JobRequest(problem_set="table-to-fridge", seed=3))
    status = client.wait(job.id, timeout=300)
    status.result.solution  # a Solution

Errors from the service come back as `ServiceError` with the service's one-line detail.
With `token` (default `$PIGI_API_TOKEN`; "" sends none) every request carries it as a
bearer token (services/auth.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import httpx

from services.auth import bearer_headers, resolve_token
from shared.schemas import Problem
from shared.schemas.jobs import JobAccepted, JobList, JobRequest, JobStatus, QueueInfo
from shared.schemas.scoring import ScoreRequest, ScoreResponse
from shared.schemas.solution import Solution


class ServiceError(RuntimeError):
    """The service answered with an error (or could not be reached)."""

    def __init__(self, message: str, status_code: int | None = None) -> None:
        super().__init__(message)
        self.status_code = status_code


def _detail(response: httpx.Response) -> str:
    try:
        detail = response.json().get("detail")
    except ValueError:
        return response.text[:300]
    if isinstance(detail, list) and detail:  # FastAPI validation errors
        first = detail[0]
        where = ".".join(str(p) for p in first.get("loc", [])[1:]) or "(body)"
        more = f" (and {len(detail) - 1} more errors)" if len(detail) > 1 else ""
        return f"{where}: {first.get('msg')}{more}"
    return str(detail)


class _Http:
    def __init__(
        self,
        url: str,
        timeout: float = 30.0,
        transport: httpx.BaseTransport | None = None,
        token: str | None = None,
    ):
        self.url = url.rstrip("/")
        self.http = httpx.Client(
            base_url=self.url,
            timeout=timeout,
            transport=transport,
            headers=bearer_headers(resolve_token(token)),
        )

    def _call(self, method: str, path: str, **kwargs) -> httpx.Response:
        try:
            response = self.http.request(method, path, **kwargs)
        except httpx.HTTPError as err:
            raise ServiceError(f"{self.url}{path}: {type(err).__name__}: {err}") from None
        if response.status_code >= 400:
            raise ServiceError(
                f"{method} {path}: HTTP {response.status_code}: {_detail(response)}",
                response.status_code,
            )
        return response

    def close(self) -> None:
        self.http.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class PlannerClient(_Http):
    def submit(self, request: JobRequest | dict) -> JobAccepted:
        if isinstance(request, JobRequest):
            body = request.model_dump(mode="json", exclude_none=True)
        else:
            body = request
        return JobAccepted.model_validate(self._call("POST", "/v1/jobs", json=body).json())

    def status(self, job_id: str) -> JobStatus:
        return JobStatus.model_validate(self._call("GET", f"/v1/jobs/{job_id}").json())

    def solution(self, job_id: str) -> Solution:
        return Solution.model_validate(self._call("GET", f"/v1/jobs/{job_id}/solution").json())

    def cancel(self, job_id: str) -> JobStatus:
        return JobStatus.model_validate(self._call("DELETE", f"/v1/jobs/{job_id}").json())

    def jobs(self, limit: int | None = None) -> JobList:
        params = {"limit": limit} if limit else None
        return JobList.model_validate(self._call("GET", "/v1/jobs", params=params).json())

    def queue(self) -> QueueInfo:
        return QueueInfo.model_validate(self._call("GET", "/v1/queue").json())

    def wait(
        self,
        job_id: str,
        timeout: float = 600.0,
        poll: float = 0.25,
        on_status: Callable[[JobStatus], None] | None = None,
    ) -> JobStatus:
        """Poll until the job is done (finished, failed, canceled, stopped); TimeoutError else."""
        deadline = time.monotonic() + timeout
        while True:
            status = self.status(job_id)
            if on_status:
                on_status(status)
            if status.state.done:
                return status
            if time.monotonic() > deadline:
                raise TimeoutError(f"job {job_id} still {status.state.value} after {timeout} s")
            time.sleep(poll)


class ScorerClient(_Http):
    def score(self, problem: Problem, plans: list[str]) -> ScoreResponse:
        body = ScoreRequest(problem=problem, plans=plans).model_dump(mode="json")
        return ScoreResponse.model_validate(self._call("POST", "/v1/score", json=body).json())


class RendererClient(_Http):
    def replay(self, body: dict) -> bytes:
        """POST /v1/replay (a Solution and how to draw it, as JSON): the GIF's bytes."""
        return self._call("POST", "/v1/replay", json=body).content


def submit(url: str, request: JobRequest | dict, timeout: float = 30.0) -> JobAccepted:
    with PlannerClient(url, timeout) as c:
        return c.submit(request)


def status(url: str, job_id: str, timeout: float = 30.0) -> JobStatus:
    with PlannerClient(url, timeout) as c:
        return c.status(job_id)


def wait(url: str, job_id: str, timeout: float = 600.0, poll: float = 0.25) -> JobStatus:
    with PlannerClient(url) as c:
        return c.wait(job_id, timeout=timeout, poll=poll)


def score(url: str, problem: Problem, plans: list[str], timeout: float = 30.0) -> ScoreResponse:
    with ScorerClient(url, timeout) as c:
        return c.score(problem, plans)
