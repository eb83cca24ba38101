"""Fuzzing every service in-process (issue 17): never a 5xx, and answers as documented.

* Schema-driven: schemathesis generates requests for every operation of each app's
  OpenAPI and checks that none is a server error and every documented response conforms
  to its schema.
* Hostile problems (tests/strategies/problems.py): valid generated problems with one
  thing changed, posted to each service; a 4xx is JSON naming the field, a 2xx only for
  what need not be refused, never a 5xx.

The planner API runs on a real embedded Redis (no worker: accepted jobs stay queued);
the scorer with the shipped model, rendering in-process. `make test` runs a few cases per
operation; the slow variants run the issue's 200 per operation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest
import schemathesis
from fastapi import FastAPI
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, Phase, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from services.planner.api import create_app as planner_app
from services.planner.api.settings import Settings as PlannerSettings
from services.renderer.api import create_app as renderer_app
from services.renderer.settings import Settings as RendererSettings
from services.scorer.api import create_app as scorer_app
from services.scorer.settings import Settings as ScorerSettings
from services.stack.redis_server import start_redis
from services.stack.stack import free_port
from tests.strategies.problems import ENDPOINTS, Mutant, judge, mutants

MODEL = Path(__file__).parents[2] / "models" / "fridges.pt"
FAST_CASES = 20  # per operation in `make test`
SLOW_CASES = 200  # per operation, the count
FAST_MUTANTS = 60  # hostile problems per service in `make test`
SLOW_MUTANTS = 500
CHECKS = [not_a_server_error, response_schema_conformance]
# Probes answer 503 by design when not ready: the planner's /readyz with no worker alive
# (none runs here). Their body is still checked against the contract.
NOT_READY = {"GET /readyz"}


@pytest.fixture(scope="module")
def redis_url(tmp_path_factory):
    port = free_port()
    proc = start_redis(port, tmp_path_factory.mktemp("redis"))
    yield f"redis://127.0.0.1:{port}/0"
    proc.kill()
    proc.wait()


@pytest.fixture(autouse=True)
def _no_token(monkeypatch):
    monkeypatch.delenv("PIGI_API_TOKEN", raising=False)


def _scorer() -> FastAPI:
    if not MODEL.exists():
        pytest.skip(f"no model at {MODEL}")
    return scorer_app(ScorerSettings(model_path=str(MODEL)))


@pytest.fixture(scope="module")
def apps(redis_url) -> dict[str, Callable[[], FastAPI]]:
    return {
        "renderer": lambda: renderer_app(RendererSettings()),
        "scorer": _scorer,
        "planner": lambda: planner_app(
            PlannerSettings(redis_url=redis_url, queue="fuzz", max_k=50, max_queued=100_000)
        ),
    }


def _fuzz_settings(n: int) -> settings:
    return settings(
        max_examples=n,
        deadline=None,
        database=None,
        derandomize=True,
        phases=[Phase.explicit, Phase.generate],
        suppress_health_check=list(HealthCheck),
    )


def _fuzz_operation(operation, cases: int, failures: list[str]) -> int:
    """`cases` generated requests to one operation; failures appended; how many ran."""
    name = f"{operation.method.upper()} {operation.path}"
    ran = [0]

    @_fuzz_settings(cases)
    @given(operation.as_strategy())
    def run(case) -> None:
        ran[0] += 1
        response = case.call()
        checks = CHECKS
        if name in NOT_READY and response.status_code == 503:
            checks = [response_schema_conformance]
            problem = judge(None, 400, response.text)  # judged as a refusal: JSON, a detail
            if problem is not None:
                failures.append(f"{name}: {problem}")
        try:
            case.validate_response(response, checks=checks)
        except Exception as err:  # schemathesis' FailureGroup: the report is its text
            failures.append(f"{name}: {str(err)[:1500]}")

    run()
    return ran[0]


def _schema_fuzz(app: FastAPI, cases: int) -> tuple[dict[str, int], list[str]]:
    """Every operation of the app's OpenAPI, `cases` generated requests each: the count of
    cases per operation and the failures (operation, check, reply)."""
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    failures: list[str] = []
    counts = {}
    for result in schema.get_all_operations():
        operation = result.ok()
        name = f"{operation.method.upper()} {operation.path}"
        counts[name] = _fuzz_operation(operation, cases, failures)
    return counts, failures


def _mutant_fuzz(app: FastAPI, service: str, n: int) -> tuple[dict[str, int], list[str], float]:
    """`n` hostile problems to each of the service's endpoints: the answers by status, the
    contract's failures and the slowest answer in seconds."""
    client = TestClient(app, raise_server_exceptions=False)
    statuses: dict[str, int] = {}
    failures: list[str] = []
    slowest = [0.0]

    @_fuzz_settings(n)
    @given(mutants())
    def run(mutant: Mutant) -> None:
        for endpoint, wrap in ENDPOINTS[service]:
            body = mutant.dumps(wrap(mutant.problem))
            start = time.perf_counter()
            reply = client.post(
                endpoint, content=body, headers={"content-type": "application/json"}
            )
            slowest[0] = max(slowest[0], time.perf_counter() - start)
            key = f"{endpoint} {reply.status_code}"
            statuses[key] = statuses.get(key, 0) + 1
            problem = judge(mutant, reply.status_code, reply.text)
            if problem is not None:
                failures.append(f"{endpoint} {mutant.describe()}: {problem}")

    run()
    return statuses, failures, slowest[0]


SERVICES = ["renderer", "scorer", "planner"]


@pytest.mark.parametrize("service", SERVICES)
def test_schema_fuzz_finds_no_server_error(apps, service):
    counts, failures = _schema_fuzz(apps[service](), FAST_CASES)
    assert counts and all(counts.values()), counts
    assert not failures, "\n\n".join(failures[:5])


@pytest.mark.parametrize("service", SERVICES)
def test_hostile_problems_are_refused_cleanly(apps, service):
    statuses, failures, _ = _mutant_fuzz(apps[service](), service, FAST_MUTANTS)
    assert sum(statuses.values()) >= FAST_MUTANTS * len(ENDPOINTS[service])
    assert not failures, "\n".join(failures[:10])


@pytest.mark.slow
@pytest.mark.parametrize("service", SERVICES)
def test_schema_fuzz_200_cases_per_operation(apps, service):
    counts, failures = _schema_fuzz(apps[service](), SLOW_CASES)
    assert counts and all(counts.values()), counts
    assert not failures, "\n\n".join(failures[:5])


@pytest.mark.slow
@pytest.mark.parametrize("service", SERVICES)
def test_hostile_problems_many(apps, service):
    _, failures, slowest = _mutant_fuzz(apps[service](), service, SLOW_MUTANTS)
    assert not failures, "\n".join(failures[:10])
    assert slowest < 10.0, f"the slowest answer took {slowest:.1f} s"
