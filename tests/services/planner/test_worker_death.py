"""A job whose worker died is run again while it has retries left, each failed attempt
recorded with its reason; an exception is never retried. Real Redis; the dead worker is a
worker that takes a job and never heartbeats again (its 1 s heartbeat TTL runs out), the
real SIGKILL is in tests/services/test_stack.py."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from services.planner.api import create_app
from services.planner.api.settings import Settings
from services.planner.worker import make_worker

SMALL = {"k": 10, "plan_seconds": 3.0, "plan_attempts": 20, "max_seconds": 60.0}


@pytest.fixture
def settings(redis_url, request):
    return Settings(redis_url=redis_url, queue=f"d-{request.node.name}", max_k=50)


@pytest.fixture
def client(settings):
    return TestClient(create_app(settings))


def submit(client, **options) -> dict:
    body = {"problem_set": "table-to-fridge", "seed": 2, "options": {**SMALL, **options}}
    r = client.post("/v1/jobs", json=body)
    assert r.status_code == 202, r.text
    return r.json()


def take_and_die(settings: Settings) -> str:
    """A worker takes the next job, marks it started and is never heard from again."""
    worker = make_worker(
        settings.redis_url, [settings.queue], heartbeat_interval=1, heartbeat_grace=0
    )
    job, _ = worker.dequeue_job_and_maintain_ttl(timeout=1)
    worker.prepare_execution(job)
    worker.prepare_job_execution(job)
    time.sleep(1.5)  # the execution's heartbeat TTL (1 s) runs out
    return worker.name


def work(settings: Settings) -> None:
    make_worker(settings.redis_url, [settings.queue]).work(burst=True, with_scheduler=False)


@pytest.mark.slow  # kills a worker process
def test_a_dead_workers_job_is_retried_once_by_default(client, settings):
    job = submit(client)
    assert client.get(job["url"]).json()["retries_left"] == 1
    dead = take_and_die(settings)
    status = client.get(job["url"]).json()  # reading runs the cleanup
    assert status["state"] == "queued", status
    assert status["attempt"] == 2 and status["retries_left"] == 0
    [failure] = status["failed_attempts"]
    assert failure["attempt"] == 1 and failure["worker"] == dead
    assert failure["reason"] == (
        f"worker died: worker {dead} stopped sending heartbeats while running the job"
    )
    work(settings)
    status = client.get(job["url"]).json()
    assert status["state"] == "finished" and status["result"]["success"], status
    assert status["attempt"] == 2 and len(status["failed_attempts"]) == 1
    assert status["error"] is None


def test_without_retries_a_dead_workers_job_fails_with_the_reason(client, settings):
    job = submit(client, retries=0)
    dead = take_and_die(settings)
    status = client.get(job["url"]).json()
    assert status["state"] == "failed", status
    assert status["error"].startswith(f"worker died: worker {dead}")
    assert status["attempt"] == 1 and status["retries_left"] == 0
    assert client.get("/v1/queue").json()["queued"] == 0


def test_the_service_setting_sets_the_default(redis_url, request):
    settings = Settings(redis_url=redis_url, queue=f"d-{request.node.name}", retries=3)
    client = TestClient(create_app(settings))
    job = submit(client)
    assert client.get(job["url"]).json()["retries_left"] == 3
    assert client.get(submit(client, retries=0)["url"]).json()["retries_left"] == 0
    r = client.post(
        "/v1/jobs",
        json={"problem_set": "table-to-fridge", "seed": 2, "options": {"retries": 11}},
    )
    assert r.status_code == 422 and "retries" in r.text
    with pytest.raises(ValueError, match="retries"):
        Settings(retries=-1)


def test_a_canceled_job_whose_worker_died_is_not_retried(client, settings):
    """DELETE said it would end canceled: a dead worker does not make that untrue."""
    job = submit(client)
    worker = make_worker(
        settings.redis_url, [settings.queue], heartbeat_interval=1, heartbeat_grace=0
    )
    rq_job, _ = worker.dequeue_job_and_maintain_ttl(timeout=1)
    worker.prepare_execution(rq_job)
    worker.prepare_job_execution(rq_job)
    asked = client.delete(job["url"])
    assert asked.status_code == 200 and asked.json()["state"] == "started"
    assert asked.json()["cancel_requested"]
    time.sleep(1.5)
    status = client.get(job["url"]).json()
    assert status["state"] == "canceled", status
    assert status["error"].startswith("worker died")
    assert client.get("/v1/queue").json()["queued"] == 0
