"""Fuzzing the live stack over HTTP (issue 17): no 5xx, refusals answered fast.

Brings the local stack up (renderer, scorer with the shipped model, planner API; no
worker, so accepted jobs stay queued and the machine is left to the services) and sends
each service at least `--cases` requests:

* schema-driven: schemathesis generates requests for every operation of the service's
  OpenAPI (`--schema-share` of the cases, spread over the operations that take input);
  checked for server errors and response-schema conformance;
* hostile problems (tests/strategies/problems.py): valid generated problems with one
  thing changed, posted to each endpoint that takes a problem (the planner's accepted
  jobs are then read back and canceled, so the status path sees them too); judged by
  the same contract as the tests (4xx JSON naming the field, 2xx only where allowed).

Reports per service: cases, answers by status, the 5xx count (target 0), contract
failures, the slowest answer overall and the slowest refused one (target under 2 s),
and what it was.

    python bench/fuzz.py --out bench/results/fuzz.json           # 5,000 cases per service
    python bench/fuzz.py --cases 300 --out /tmp/fuzz.json        # a quick look
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import httpx
import schemathesis
from bench_output import emit
from hypothesis import HealthCheck, Phase, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from services.planner.dataset.generate import code_version
from services.stack.stack import StackConfig, down, up
from tests.strategies.problems import ENDPOINTS, Mutant, judge, mutants

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "fridges.pt"
CHECKS = [not_a_server_error, response_schema_conformance]
NOT_READY = {"GET /readyz"}  # a probe's 503 is its answer (the planner has no worker here)
REFUSED_TARGET_S = 2.0


@dataclass
class Tally:
    """What one service answered."""

    cases: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    server_errors: int = 0
    failures: list[str] = field(default_factory=list)
    failure_count: int = 0
    slowest_s: float = 0.0
    slowest: str = ""
    slowest_refused_s: float = 0.0
    slowest_refused: str = ""
    schema_cases: dict[str, int] = field(default_factory=dict)
    mutant_cases: dict[str, int] = field(default_factory=dict)
    schema_seconds: float = 0.0
    mutant_seconds: float = 0.0

    def answer(self, what: str, status: int, seconds: float, problem: str | None) -> None:
        self.cases += 1
        self.statuses[str(status)] = self.statuses.get(str(status), 0) + 1
        if status >= 500 and not probe(what, status):
            self.server_errors += 1
        if problem is not None:
            self.failure_count += 1
            if len(self.failures) < 20:
                self.failures.append(f"{what}: {problem}"[:1500])
        if seconds > self.slowest_s:
            self.slowest_s, self.slowest = seconds, f"{what} -> {status}"
        if 400 <= status < 500 and seconds > self.slowest_refused_s:
            self.slowest_refused_s, self.slowest_refused = seconds, f"{what} -> {status}"

    def as_json(self) -> dict:
        return {
            "cases": self.cases,
            "server_errors": self.server_errors,
            "contract_failures": self.failure_count,
            "slowest_s": round(self.slowest_s, 4),
            "slowest": self.slowest,
            "slowest_refused_s": round(self.slowest_refused_s, 4),
            "slowest_refused": self.slowest_refused,
            "statuses": dict(sorted(self.statuses.items())),
            "schema_cases": self.schema_cases,
            "mutant_cases": self.mutant_cases,
            "schema_seconds": round(self.schema_seconds, 1),
            "mutant_seconds": round(self.mutant_seconds, 1),
            "failures": self.failures,
        }


def probe(what: str, status: int) -> bool:
    return status == 503 and any(what.startswith(p) for p in NOT_READY)


def _settings(n: int) -> settings:
    return settings(
        max_examples=n,
        deadline=None,
        database=None,
        phases=[Phase.explicit, Phase.generate],
        suppress_health_check=list(HealthCheck),
    )


def _fuzz_operation(url: str, operation, per_operation: int, tally: Tally) -> None:
    name = f"{operation.method.upper()} {operation.path}"
    tally.schema_cases[name] = 0

    @_settings(per_operation)
    @given(operation.as_strategy())
    def run(case) -> None:
        start = time.perf_counter()
        response = case.call(base_url=url, timeout=60)
        seconds = time.perf_counter() - start
        tally.schema_cases[name] += 1
        problem = None
        checks = [response_schema_conformance] if probe(name, response.status_code) else CHECKS
        try:
            case.validate_response(response, checks=checks)
        except Exception as err:  # schemathesis' FailureGroup: the report is its text
            problem = str(err)[:1200]
        tally.answer(name, response.status_code, seconds, problem)

    run()


def fuzz_schema(url: str, per_operation: int, tally: Tally) -> None:
    """schemathesis over every operation of the service's OpenAPI, live."""
    schema = schemathesis.openapi.from_url(f"{url}/openapi.json")
    for result in schema.get_all_operations():
        _fuzz_operation(url, result.ok(), per_operation, tally)


def fuzz_problems(url: str, service: str, n: int, tally: Tally) -> None:
    """`n` hostile problems to each endpoint of the service that takes one."""
    client = httpx.Client(base_url=url, timeout=60)

    def send(method: str, path: str, what: str, mutant: Mutant | None, **kwargs):
        start = time.perf_counter()
        reply = client.request(method, path, **kwargs)
        seconds = time.perf_counter() - start
        tally.answer(what, reply.status_code, seconds, judge(mutant, reply.status_code, reply.text))
        return reply

    @_settings(n)
    @given(mutants())
    def run(mutant: Mutant) -> None:
        tally.mutant_cases[mutant.kind] = tally.mutant_cases.get(mutant.kind, 0) + 1
        for endpoint, wrap in ENDPOINTS[service]:
            body = mutant.dumps(wrap(mutant.problem))
            what = f"POST {endpoint} {mutant.describe()}"
            reply = send(
                "POST",
                endpoint,
                what,
                mutant,
                content=body,
                headers={"content-type": "application/json"},
            )
            if service == "planner" and reply.status_code == 202:
                job = reply.json()["url"]
                send("GET", job, f"GET /v1/jobs/{{id}} ({mutant.describe()})", None)
                send("DELETE", job, f"DELETE /v1/jobs/{{id}} ({mutant.describe()})", None)

    run()
    client.close()


def mutant_requests(service: str) -> int:
    return len(ENDPOINTS[service])


def fuzz_service(url: str, service: str, cases: int, schema_share: float) -> Tally:
    tally = Tally()
    schema = httpx.get(f"{url}/openapi.json", timeout=30).json()
    with_input = sum(
        1
        for item in schema["paths"].values()
        for op in item.values()
        if isinstance(op, dict) and (op.get("parameters") or op.get("requestBody"))
    )
    per_operation = max(1, int(cases * schema_share / max(with_input, 1)))
    start = time.perf_counter()
    fuzz_schema(url, per_operation, tally)
    schema_seconds = time.perf_counter() - start
    remaining = max(cases - tally.cases, 0)
    # a planner mutant the API accepts costs two more requests (read back, cancel)
    n = -(-remaining // mutant_requests(service))
    start = time.perf_counter()
    fuzz_problems(url, service, n, tally)
    while tally.cases < cases:  # hypothesis may stop short of max_examples
        fuzz_problems(url, service, -(-(cases - tally.cases) // mutant_requests(service)), tally)
    tally.schema_seconds = schema_seconds
    tally.mutant_seconds = time.perf_counter() - start
    return tally


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=5000, help="at least this many per service")
    parser.add_argument(
        "--schema-share", type=float, default=0.4, help="of the cases: schema-generated"
    )
    parser.add_argument("--services", default="renderer,scorer,planner")
    parser.add_argument("--out", default="bench/results/fuzz.json")
    args = parser.parse_args()
    if not MODEL.exists():
        raise SystemExit(f"no model at {MODEL}: the scorer needs one")
    load = os.getloadavg()
    results = {}
    wall = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pigi-fuzz-") as directory:
        config = StackConfig(
            dir=Path(directory),
            workers=0,
            model=str(MODEL),
            redis_url=None,
            renderer=True,
            ports={"redis": 0, "planner": 0, "renderer": 0, "scorer": 0},
            env={"OMP_NUM_THREADS": "1", "PIGI_PLANNER_MAX_QUEUED": "1000000"},
            api_token=None,
            persist=False,
        )
        state = up(config)
        urls = {
            "renderer": state.renderer_url,
            "scorer": state.scorer_url,
            "planner": state.planner_url,
        }
        try:
            for service in args.services.split(","):
                tally = fuzz_service(urls[service], service, args.cases, args.schema_share)
                results[service] = tally.as_json()
                print(
                    service,
                    json.dumps(
                        {
                            k: results[service][k]
                            for k in (
                                "cases",
                                "server_errors",
                                "contract_failures",
                                "slowest_s",
                                "slowest_refused_s",
                            )
                        }
                    ),
                    flush=True,
                )
        finally:
            down(Path(directory))
    out = {
        "bench": "fuzz",
        "cases_per_service": args.cases,
        "schema_share": args.schema_share,
        "targets": {"server_errors": 0, "slowest_refused_s": REFUSED_TARGET_S},
        "met": all(
            r["server_errors"] == 0
            and r["contract_failures"] == 0
            and r["slowest_refused_s"] < REFUSED_TARGET_S
            for r in results.values()
        ),
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_at_start": [round(x, 2) for x in load],
            "python": platform.python_version(),
        },
        "wall_seconds": round(time.perf_counter() - wall, 1),
        "code": code_version(),
        "services": results,
    }
    emit(out, args.out, indent=1)


if __name__ == "__main__":
    main()
