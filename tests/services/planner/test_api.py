"""The planner API over a real (embedded) Redis; jobs run by an in-process burst worker."""

from __future__ import annotations

import io

import pytest
from fastapi.testclient import TestClient
from PIL import Image

from services.planner.api import create_app
from services.planner.api.settings import Settings
from services.planner.worker import make_worker
from services.stack.stack import free_port

SMALL = {"k": 10, "plan_seconds": 3.0, "plan_attempts": 20, "max_seconds": 60.0}


@pytest.fixture
def settings(redis_url, request):
    return Settings(redis_url=redis_url, queue=f"t-{request.node.name}", max_k=50)


@pytest.fixture
def client(settings):
    return TestClient(create_app(settings))


def work(settings: Settings) -> None:
    make_worker(settings.redis_url, [settings.queue]).work(burst=True, with_scheduler=False)


def test_settings_read_the_shared_redis_url(monkeypatch):
    monkeypatch.setenv("PIGI_REDIS_URL", "redis://elsewhere:1/2")
    monkeypatch.setenv("PIGI_PLANNER_SCORER_URL", "http://scorer:8004")
    s = Settings()
    assert s.redis_url == "redis://elsewhere:1/2" and s.scorer_url == "http://scorer:8004"


def test_job_lifecycle(client, settings):
    r = client.post(
        "/v1/jobs", json={"problem_set": "table-to-fridge", "seed": 2, "options": SMALL}
    )
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["state"] == "queued" and job["url"] == f"/v1/jobs/{job['id']}"
    status = client.get(job["url"]).json()
    assert status["state"] == "queued" and status["progress"]["stage"] == "queued"
    assert status["request"]["seed"] == 2
    r = client.get(f"{job['url']}/solution")
    assert r.status_code == 409 and "queued" in r.json()["detail"]
    assert client.get("/v1/queue").json()["queued"] == 1

    work(settings)
    status = client.get(job["url"]).json()
    assert status["state"] == "finished", status
    assert status["result"]["success"] and status["error"] is None
    assert status["queue_seconds"] is not None and status["started_at"] and status["ended_at"]
    assert status["progress"]["attempts_done"] == status["result"]["attempts"]
    solution = client.get(f"{job['url']}/solution").json()
    assert solution["planner"] == "baseline" and solution["statistics"]["success"]
    listed = client.get("/v1/jobs").json()["jobs"]
    assert [j["id"] for j in listed] == [job["id"]]
    info = client.get("/v1/queue").json()
    assert info["finished"] == 1 and info["queued"] == 0


def test_cancel_a_queued_job(client, settings):
    body = {"problem_set": "table-to-fridge", "seed": 1, "options": SMALL}
    job = client.post("/v1/jobs", json=body).json()
    r = client.delete(job["url"])
    assert r.status_code == 200 and r.json()["state"] == "canceled"
    again = client.delete(job["url"])
    assert again.status_code == 409 and "is canceled;" in again.json()["detail"]
    assert client.delete("/v1/jobs/nope").status_code == 404
    # listed and counted as what it is
    listed = client.get("/v1/jobs", params={"status": "canceled"}).json()["jobs"]
    assert [j["id"] for j in listed] == [job["id"]]
    info = client.get("/v1/queue").json()
    assert (info["canceled"], info["queued"], info["failed"]) == (1, 0, 0)
    assert 'pigi_planner_jobs{state="canceled"} 1.0' in client.get("/metrics").text


def test_a_running_job_stopped_on_request_ends_canceled(client, settings):
    """The worker marks the job's meta as it stops; the API reads that mark, not the text."""
    from services.planner.cancel import request_cancel
    from services.planner.worker import connect

    body = {"problem_set": "table-to-fridge", "seed": 1, "options": SMALL}
    job = client.post("/v1/jobs", json=body).json()
    # What DELETE does once a job runs: the flag its worker checks before each task plan.
    request_cancel(connect(settings.redis_url), job["id"], ttl=60)
    work(settings)
    status = client.get(job["url"]).json()
    assert status["state"] == "canceled", status
    assert "canceled on request while running, after 0 task plans" in status["error"]
    assert not status["cancel_requested"]
    # rq keeps it among its failed jobs; the API counts and lists it as canceled
    info = client.get("/v1/queue").json()
    assert (info["canceled"], info["failed"]) == (1, 0)
    listed = client.get("/v1/jobs", params={"status": "canceled"}).json()["jobs"]
    assert [j["id"] for j in listed] == [job["id"]]
    again = client.delete(job["url"])
    assert again.status_code == 409 and "is canceled;" in again.json()["detail"]


def test_planners_by_name_and_an_unknown_one_refused(client, settings):
    body = {"problem_set": "table-to-fridge", "seed": 1, "options": SMALL}
    r = client.post("/v1/jobs", json={**body, "planner": "baseline-paper"})
    assert r.status_code == 202, r.text
    status = client.get(r.json()["url"]).json()
    assert status["request"]["planner"] == "baseline-paper"
    r = client.post("/v1/jobs", json={**body, "planner": "nope"})
    assert r.status_code == 422 and "baseline-paper" in r.text
    r = client.post("/v1/jobs", json={**body, "options": {**SMALL, "precheck": False}})
    assert r.status_code == 202, r.text


def test_job_timeout_follows_the_budget_and_results_keep_a_week(client, settings):
    from rq.job import Job
    from rq.serializers import JSONSerializer

    from services.planner.worker import connect

    def enqueued(options: dict) -> Job:
        body = {"problem_set": "table-to-fridge", "seed": 1, "options": options}
        job_id = client.post("/v1/jobs", json=body).json()["id"]
        return Job.fetch(job_id, connection=connect(settings.redis_url), serializer=JSONSerializer)

    short = enqueued(SMALL)  # cap 60 s, plans 3 s, margin 60 s
    assert short.timeout == 60 + 3 + 60
    assert short.result_ttl == 7 * 86400 and short.failure_ttl == 7 * 86400
    uncapped = enqueued({"k": 10, "plan_seconds": 20.0})  # the service's cap applies
    assert uncapped.timeout == settings.max_seconds + 20 + 60
    assert uncapped.args[0]["max_seconds"] == settings.max_seconds


def test_refusals_name_the_culprit(client):
    r = client.post("/v1/jobs", json={"problem_set": "nowhere", "seed": 1})
    assert r.status_code == 422 and "nowhere" in r.json()["detail"]
    r = client.post(
        "/v1/jobs", json={"problem_set": "table-to-fridge", "seed": 1, "options": {"k": 51}}
    )
    assert r.status_code == 422 and "max_k=50" in r.json()["detail"]
    r = client.post("/v1/jobs", json={"problem_set": "table-to-fridge"})
    assert r.status_code == 422
    r = client.post("/v1/jobs", json={"problem_set": "table-to-fridge", "seed": 1, "x": 1})
    assert r.status_code == 422
    assert client.get("/v1/jobs/unknown-id").status_code == 404
    assert 'pigi_planner_jobs_refused_total{reason="limit"} 2.0' in client.get("/metrics").text


def test_pigi_job_without_scorer_is_flagged(client, settings):
    job = client.post(
        "/v1/jobs",
        json={"problem_set": "table-to-fridge", "seed": 2, "planner": "pigi", "options": SMALL},
    ).json()
    work(settings)
    result = client.get(job["url"]).json()["result"]
    assert result["planner"] == "pigi" and result["scorer_unavailable"] and result["success"]


def test_redis_down_is_503_not_500():
    app = create_app(Settings(redis_url=f"redis://127.0.0.1:{free_port()}/0"))
    client = TestClient(app)
    assert client.get("/healthz").status_code == 200
    assert client.get("/readyz").status_code == 503
    r = client.post("/v1/jobs", json={"problem_set": "table-to-fridge", "seed": 1})
    assert r.status_code == 503 and "Redis" in r.json()["detail"]
    assert client.get("/v1/jobs/x").status_code == 503


def _inline(**options) -> dict:
    from tests.builders import one_fridge_problem

    return {
        "problem": one_fridge_problem().model_dump(mode="json"),
        "options": {**SMALL, **options},
    }


def test_a_jobs_replay_is_404_409_then_a_gif_drawn_once(client, settings):
    r = client.get("/v1/jobs/no-such-job/replay.gif")
    assert r.status_code == 404 and "no-such-job" in r.json()["detail"]
    solved = client.post("/v1/jobs", json=_inline()).json()
    unsolved = client.post("/v1/jobs", json=_inline(plan_seconds=0.001)).json()  # no time to refine
    r = client.get(f"{solved['url']}/replay.gif")
    assert r.status_code == 409 and r.headers["content-type"] == "application/json"
    assert r.json()["detail"] == f"job {solved['id']} is queued"

    work(settings)
    small = "?fps=2&seconds=1&width=64&height=48"
    r = client.get(f"{solved['url']}/replay.gif{small}")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "image/gif" and r.headers["x-replay-cache"] == "miss"
    assert Image.open(io.BytesIO(r.content)).size == (64, 48)
    again = client.get(f"{solved['url']}/replay.gif{small}")
    assert again.headers["x-replay-cache"] == "hit" and again.content == r.content
    other = client.get(f"{solved['url']}/replay.gif?fps=1&seconds=1&width=64&height=48")
    assert other.headers["x-replay-cache"] == "miss"
    r = client.get(f"{unsolved['url']}/replay.gif")
    assert r.status_code == 409 and "finished without a solution" in r.json()["detail"]
    r = client.get(f"{solved['url']}/replay.gif?fps=30&seconds=20")
    assert r.status_code == 422 and "exceeds the limit 300" in r.json()["detail"]
    r = client.get(f"{solved['url']}/replay.gif?fps=1&seconds=1&camera=side")
    assert r.status_code == 422 and "no camera 'side'" in r.json()["detail"]
    r = client.get(f"{solved['url']}/replay.gif?fps=0")
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "fps"]
    metrics = client.get("/metrics").text
    assert 'pigi_planner_replays_total{source="cached"} 1.0' in metrics
    assert 'pigi_planner_replays_total{source="drawn"} 2.0' in metrics


def test_an_unreachable_renderer_is_a_503(settings):
    broken = settings.model_copy(update={"renderer_url": f"http://127.0.0.1:{free_port()}"})
    app = create_app(broken)
    job = TestClient(app).post("/v1/jobs", json=_inline()).json()
    work(settings)
    r = TestClient(app).get(f"{job['url']}/replay.gif?fps=1&seconds=1")
    assert r.status_code == 503 and "renderer at http://127.0.0.1" in r.json()["detail"]


def test_the_dashboard_is_served(client):
    r = client.get("/", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/ui"
    page = client.get("/ui")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert '<form id="submit-form"' in page.text and '<table id="jobs">' in page.text
    assert '<option value="fridge-to-fridge">' in page.text  # the service's problem sets
    assert '<option value="baseline" selected>' in page.text
    assert "$" not in page.text  # every placeholder filled
    job = client.get("/ui/jobs/some-id")
    assert job.status_code == 200 and '<table id="attempts">' in job.text
    script = client.get("/ui/static/app.js")
    assert script.status_code == 200 and "javascript" in script.headers["content-type"]
    assert "localStorage" in script.text and "/v1/queue" in script.text
    assert client.get("/ui/static/style.css").headers["content-type"].startswith("text/css")
    assert client.get("/ui/static/missing.js").status_code == 404
    assert "/ui" not in client.get("/openapi.json").json()["paths"]


def test_metrics_time_each_request_by_route_not_by_path(client):
    """The server's own seconds per request: one series per route template (every job id
    is one route), and one for paths no route took, so ids never become labels."""
    for job_id in ("a1", "b2", "c3"):
        assert client.get(f"/v1/jobs/{job_id}").status_code == 404
    assert client.get("/no/such/path").status_code == 404
    metrics = client.get("/metrics").text
    route = 'method="GET",route="/v1/jobs/{job_id}"'
    assert f"pigi_planner_request_seconds_count{{{route}}} 3.0" in metrics
    assert 'pigi_planner_request_seconds_count{method="GET",route="unmatched"} 1.0' in metrics
    assert "a1" not in metrics and "/no/such/path" not in metrics
