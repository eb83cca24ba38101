"""The PIGINet scorer over HTTP: the planner's scorer protocol backed by the scorer service.

HttpScorer("http://127.0.0.1:8004").score(problem, plans) posts one `ScoreRequest` and
returns its scores. Connection failures, timeouts and 5xx answers are retried with
exponential backoff; when retries run out, `ScorerUnavailable` is raised. A 4xx answer
(a bad request: unknown object, too many plans) raises `ScorerRejected` at once.
With `token` (default `$PIGI_API_TOKEN`, as the workers have it) requests carry it as a
bearer token.
`prepare(problem)` (the planner calls it beside K*) asks the service to make the problem's
images and encodings ahead, once and without retries: it only saves time, and `score`
meets any trouble again.
"""

from __future__ import annotations

import time

import httpx

from services.auth import bearer_headers, resolve_token
from shared.schemas import Problem, TaskPlan
from shared.schemas.scoring import PrepareRequest, PrepareResponse, ScoreRequest, ScoreResponse


class ScorerUnavailable(RuntimeError):
    """The scorer service cannot be reached (or keeps failing)."""


class ScorerRejected(ValueError):
    """The scorer service refused the request (HTTP 4xx); the message says why."""


class HttpScorer:
    name = "pigi"
    probabilities = True  # the service's model scores are feasibility odds

    def __init__(
        self,
        url: str,
        timeout: float = 30.0,
        retries: int = 3,
        backoff: float = 0.25,
        transport: httpx.BaseTransport | None = None,
        token: str | None = None,
    ) -> None:
        self.url = url.rstrip("/")
        self.retries = retries
        self.backoff = backoff
        self.client = httpx.Client(
            base_url=self.url,
            timeout=timeout,
            transport=transport,
            headers=bearer_headers(resolve_token(token)),
        )
        self.last: ScoreResponse | None = None

    def prepare(self, problem: Problem) -> PrepareResponse | None:
        """The service's answer, or None when it could not prepare (`score` then retries
        and reports)."""
        body = PrepareRequest(problem=problem).model_dump(mode="json")
        try:
            response = self.client.post("/v1/prepare", json=body)
        except httpx.HTTPError:
            return None
        if response.status_code != 200:
            return None
        return PrepareResponse.model_validate(response.json())

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]:
        if not plans:
            return []
        body = ScoreRequest(problem=problem, plans=[p.skeleton for p in plans])
        payload = body.model_dump(mode="json")
        error = "no attempt"
        for attempt in range(self.retries + 1):
            if attempt:
                time.sleep(self.backoff * 2 ** (attempt - 1))
            try:
                response = self.client.post("/v1/score", json=payload)
            except httpx.HTTPError as err:
                error = f"{type(err).__name__}: {err}"
                continue
            if response.status_code >= 500:
                error = f"HTTP {response.status_code}: {response.text[:200]}"
                continue
            if response.status_code >= 400:
                raise ScorerRejected(f"scorer at {self.url} refused: {_detail(response)}")
            self.last = ScoreResponse.model_validate(response.json())
            if len(self.last.scores) != len(plans):
                raise ScorerUnavailable(f"scorer at {self.url} returned a wrong number of scores")
            return self.last.scores
        raise ScorerUnavailable(
            f"scorer at {self.url} unavailable after {self.retries + 1} tries: {error}"
        )

    def close(self) -> None:
        self.client.close()


def _detail(response: httpx.Response) -> str:
    try:
        return str(response.json().get("detail"))
    except ValueError:
        return response.text[:200]
