"""Readiness counts live workers (heard from lately), not registrations; a worker whose
registration vanished registers again; the supervisor's restart counts reach /metrics."""

from __future__ import annotations

from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from rq import worker_registration
from rq.utils import now, utcformat

from services.planner import process_report
from services.planner.api import create_app
from services.planner.api.settings import Settings
from services.planner.worker import connect, make_worker


@pytest.fixture
def settings(redis_url, request):
    return Settings(redis_url=redis_url, queue=f"r-{request.node.name}")


@pytest.fixture
def client(settings):
    return TestClient(create_app(settings))


def test_readyz_is_503_until_a_worker_is_alive_and_again_when_it_falls_silent(client, settings):
    r = client.get("/readyz")
    assert r.status_code == 503 and "no live worker" in r.json()["detail"]
    assert client.get("/v1/queue").json()["workers"] == 0

    worker = make_worker(settings.redis_url, [settings.queue])
    worker.register_birth()
    try:
        worker.heartbeat()
        r = client.get("/readyz")
        assert r.status_code == 200 and r.json()["workers"] == 1
        info = client.get("/v1/queue").json()
        assert (info["workers"], info["workers_busy"], info["workers_silent"]) == (1, 0, 0)

        # killed: its registration outlives it (rq keeps it 80 s), its heartbeats stop
        old = utcformat(now() - timedelta(seconds=settings.worker_alive_seconds + 5))
        connect(settings.redis_url).hset(worker.key, "last_heartbeat", old)
        info = client.get("/v1/queue").json()
        assert (info["workers"], info["workers_silent"]) == (0, 1)
        r = client.get("/readyz")
        assert r.status_code == 503 and "1 registered" in r.json()["detail"]
        assert "pigi_planner_workers 0.0" in client.get("/metrics").text
    finally:
        worker.register_death()


def test_a_worker_registers_again_when_redis_lost_its_registration(client, settings):
    worker = make_worker(settings.redis_url, [settings.queue])
    worker.register_birth()
    try:
        conn = connect(settings.redis_url)
        worker_registration.unregister(worker)  # what a Redis restart without its data does
        conn.delete(worker.key)
        assert client.get("/v1/queue").json()["workers"] == 0
        worker.heartbeat()  # the idle loop's next beat
        assert client.get("/v1/queue").json()["workers"] == 1
    finally:
        worker.register_death()


def test_restart_counts_published_by_the_supervisor_are_on_metrics(client, settings):
    conn = connect(settings.redis_url)
    reports = [
        process_report.ProcessReport(name="worker-1", restarts=2),
        process_report.ProcessReport(name="scorer", restarts=5, state="gave-up"),
    ]
    process_report.publish(conn, reports)
    try:
        assert process_report.read(conn) == sorted(reports, key=lambda r: r.name)
        text = client.get("/metrics").text
        assert 'pigi_stack_process_restarts_total{process="worker-1"} 2.0' in text
        assert 'pigi_stack_process_given_up{process="scorer"} 1.0' in text
        assert 'pigi_stack_process_given_up{process="worker-1"} 0.0' in text
    finally:
        process_report.publish(conn, [])
    assert "pigi_stack_process_restarts_total{" not in client.get("/metrics").text


def test_a_redis_that_stops_answering_gives_503s_not_a_hung_api():
    """The status read and the submission run on the event loop: a Redis that accepts the
    connection and never replies is given `redis_timeout`, then each is a 503 naming the
    job queue, and the API goes on answering."""
    import socket

    with socket.socket() as mute:
        mute.bind(("127.0.0.1", 0))
        mute.listen(8)
        url = f"redis://127.0.0.1:{mute.getsockname()[1]}/0"
        client = TestClient(create_app(Settings(redis_url=url, redis_timeout=0.3)))
        r = client.get("/v1/jobs/some-job")
        assert r.status_code == 503 and "job queue unavailable" in r.json()["detail"]
        r = client.post("/v1/jobs", json={"problem_set": "table-to-fridge", "seed": 1})
        assert r.status_code == 503 and "job queue unavailable" in r.json()["detail"]
        assert client.get("/healthz").status_code == 200
