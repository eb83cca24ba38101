"""The job API's bounds over a real Redis: integer options past 64 bits or meaningless
are 422s naming the option, the largest accepted ones run, and ids that are no ids 404."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from rq.job import Job
from rq.serializers import JSONSerializer

from services.planner.api import create_app
from services.planner.api.settings import Settings
from services.planner.worker import connect, make_worker
from shared.schemas.limits import MAX_ATTEMPTS, MAX_SEED

JOB = {"problem_set": "table-to-fridge", "seed": 2, "options": {"k": 10}}


@pytest.fixture
def settings(redis_url, request):
    return Settings(redis_url=redis_url, queue=f"t-{request.node.name}", max_k=50)


@pytest.fixture
def client(settings, monkeypatch):
    monkeypatch.delenv("PIGI_API_TOKEN", raising=False)
    return TestClient(create_app(settings))


def _named(reply) -> str:
    assert reply.status_code == 422, reply.text
    detail = reply.json()["detail"]
    if isinstance(detail, str):  # a service limit: one line naming the option
        return detail.split(" ")[0]
    return ".".join(str(p) for p in detail[0]["loc"])


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"options": {"k": 2**70}}, "body.options.k"),
        ({"options": {"k": 0}}, "body.options.k"),
        ({"options": {"k": 51}}, "options.k"),  # over the service's max_k
        ({"options": {"plan_attempts": 2**64}}, "body.options.plan_attempts"),
        ({"options": {"plan_attempts": -3}}, "body.options.plan_attempts"),
        ({"options": {"refine_seed": 2**63}}, "body.options.refine_seed"),
        ({"options": {"refine_seed": -1}}, "body.options.refine_seed"),
        ({"options": {"plan_seconds": 0}}, "body.options.plan_seconds"),
        ({"options": {"plan_seconds": 1e12}}, "body.options.plan_seconds"),
        ({"options": {"plan_seconds": 601}}, "options.plan_seconds"),  # over max_seconds
        ({"options": {"max_seconds": 601}}, "options.max_seconds"),
        ({"seed": 2**64}, "body.seed"),
        ({"seed": -1}, "body.seed"),
    ],
)
def test_out_of_range_options_are_422_naming_them(client, change, named):
    body = {**JOB, **change, "options": {**JOB["options"], **change.get("options", {})}}
    assert _named(client.post("/v1/jobs", json=body)) == named
    assert client.get("/v1/queue").json()["queued"] == 0


@pytest.mark.slow
def test_the_largest_options_run_in_a_worker(client, settings):
    options = {
        "k": 5,
        "plan_seconds": 3.0,
        "max_seconds": 30.0,
        "plan_attempts": MAX_ATTEMPTS,
        "refine_seed": MAX_SEED,
    }
    job = client.post("/v1/jobs", json={**JOB, "options": options}).json()
    make_worker(settings.redis_url, [settings.queue]).work(burst=True, with_scheduler=False)
    status = client.get(job["url"]).json()
    assert status["state"] == "finished", status["error"]


def test_the_job_timeout_fits_the_workers_alarm(client, settings):
    """rq arms signal.alarm (a C unsigned int) with the timeout: the largest one allowed
    is far inside it."""
    options = {"k": 10, "plan_seconds": settings.max_seconds, "max_seconds": settings.max_seconds}
    job_id = client.post("/v1/jobs", json={**JOB, "options": options}).json()["id"]
    job = Job.fetch(job_id, connection=connect(settings.redis_url), serializer=JSONSerializer)
    assert job.timeout == 2 * settings.max_seconds + settings.job_timeout_margin < 2**31


@pytest.mark.parametrize("job_id", ["caf\u00e9", "\u4f5c\u696d", "a:b", "x" * 200, "a b", "%00"])
def test_ids_that_are_no_ids_are_404(client, job_id):
    for method, path in [
        ("GET", f"/v1/jobs/{job_id}"),
        ("GET", f"/v1/jobs/{job_id}/solution"),
        ("DELETE", f"/v1/jobs/{job_id}"),
    ]:
        reply = client.request(method, path)
        assert reply.status_code == 404, (method, path, reply.text)
        assert reply.json()["detail"].startswith("no job ")


def test_list_limit_is_bounded(client):
    assert _named(client.get("/v1/jobs", params={"limit": 0})) == "query.limit"
    assert client.get("/v1/jobs", params={"limit": 2**70}).status_code == 200
