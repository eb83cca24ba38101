"""Cancel is true: a DELETE that answers 200 means the job ends `canceled`, and a job that
ends first is never reported canceled. Real Redis, the API in-process, a real worker; each
race is made to happen at its moment by a hook in the worker or the job."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from services.planner import cancel as cancel_marks
from services.planner import jobs as jobs_module
from services.planner.api import create_app
from services.planner.api.settings import Settings
from services.planner.worker import connect, make_worker

# plan_seconds is a wall-clock cap: generous, so a loaded machine cannot fail the refinement
SMALL = {"k": 10, "plan_seconds": 20.0, "plan_attempts": 20, "max_seconds": 60.0}
BODY = {"problem_set": "table-to-fridge", "seed": 2, "options": SMALL}


@pytest.fixture
def settings(redis_url, request):
    return Settings(redis_url=redis_url, queue=f"c-{request.node.name}", max_k=50)


@pytest.fixture
def client(settings):
    return TestClient(create_app(settings))


def work(settings: Settings, worker=None) -> None:
    worker = worker or make_worker(settings.redis_url, [settings.queue])
    worker.work(burst=True, with_scheduler=False)


def test_the_first_mark_wins_and_both_sides_learn_which(redis_url):
    conn = connect(redis_url)
    assert cancel_marks.request_cancel(conn, "a", ttl=60)
    assert cancel_marks.request_cancel(conn, "a", ttl=60)  # asking again: still true
    assert not cancel_marks.close(conn, "a", ttl=60)  # the job must stop as canceled
    assert cancel_marks.cancel_is_requested(conn, "a")
    assert cancel_marks.close(conn, "b", ttl=60)
    assert not cancel_marks.request_cancel(conn, "b", ttl=60)  # too late: 409
    assert not cancel_marks.cancel_is_requested(conn, "b")
    cancel_marks.reopen(conn, "b")  # a retry starts: cancelable again
    assert cancel_marks.request_cancel(conn, "b", ttl=60)
    cancel_marks.reopen(conn, "a")  # reopen never clears a request
    assert cancel_marks.cancel_is_requested(conn, "a")


def test_delete_as_a_worker_takes_the_job_ends_it_canceled(client, settings):
    """The race of the finding: the job was queued when DELETE read it, and a worker had
    already taken it off the queue. The answer must still be true."""
    job = client.post("/v1/jobs", json=BODY).json()
    worker = make_worker(settings.redis_url, [settings.queue])
    taking, answers = worker.prepare_execution, []

    def prepare_execution(rq_job):
        answers.append(client.delete(job["url"]))  # dequeued, not yet started
        return taking(rq_job)

    worker.prepare_execution = prepare_execution
    work(settings, worker)
    assert answers[0].status_code == 200, answers[0].text
    assert answers[0].json()["cancel_requested"] is True
    status = client.get(job["url"]).json()
    assert status["state"] == "canceled", status
    assert "canceled on request while running, after 0 task plans" in status["error"]
    assert status["result"] is None and not status["cancel_requested"]


def test_delete_during_the_last_plan_ends_it_canceled(client, settings, monkeypatch):
    """After the last between-plans check the job still closes: the mark is seen there."""
    job = client.post("/v1/jobs", json=BODY).json()
    finished, answers = jobs_module._Reporter.finished, []

    def on_attempt(self, record):
        finished(self, record)
        if not answers:
            answers.append(client.delete(job["url"]))

    monkeypatch.setattr(jobs_module._Reporter, "finished", on_attempt)
    work(settings)
    asked = answers[0]
    assert asked.status_code == 200, asked.text
    assert asked.json()["state"] == "started" and asked.json()["cancel_requested"] is True
    status = client.get(job["url"]).json()
    assert status["state"] == "canceled", status
    assert "canceled on request while running, after 1 task plans" in status["error"]
    assert status["failed_attempts"][-1]["reason"].endswith(status["error"])


def test_delete_once_the_job_is_ending_is_refused_and_it_finishes(client, settings, monkeypatch):
    job = client.post("/v1/jobs", json=BODY).json()
    closing, answers = cancel_marks.close, []

    def close(connection, job_id, ttl):
        closed = closing(connection, job_id, ttl)
        answers.append(client.delete(job["url"]))
        return closed

    monkeypatch.setattr(cancel_marks, "close", close)
    work(settings)
    assert answers[0].status_code == 409, answers[0].text
    assert "ending on its own" in answers[0].json()["detail"]
    status = client.get(job["url"]).json()
    assert status["state"] == "finished" and status["result"]["success"], status
    assert not status["cancel_requested"] and status["error"] is None


def test_a_job_that_raises_after_a_delete_ends_canceled(client, settings, monkeypatch):
    import services.planner.batch_sorted as batch_sorted

    job = client.post("/v1/jobs", json=BODY).json()

    def plan(*args, **kwargs):
        assert client.delete(job["url"]).status_code == 200
        raise RuntimeError("sampler exploded")

    monkeypatch.setattr(batch_sorted, "plan", plan)
    work(settings)
    status = client.get(job["url"]).json()
    assert status["state"] == "canceled", status
    assert "canceled on request" in status["error"]


def test_a_failed_job_records_its_reason(client, settings, monkeypatch):
    import services.planner.batch_sorted as batch_sorted

    def plan(*args, **kwargs):
        raise RuntimeError("sampler exploded")

    monkeypatch.setattr(batch_sorted, "plan", plan)
    job = client.post("/v1/jobs", json=BODY).json()
    work(settings)
    status = client.get(job["url"]).json()
    assert status["state"] == "failed" and status["error"] == "RuntimeError: sampler exploded"
    [failure] = status["failed_attempts"]
    assert failure["attempt"] == 1 and failure["reason"] == status["error"]
    assert failure["worker"] and failure["ended_at"]
    assert status["attempt"] == 1
    assert client.delete(job["url"]).status_code == 409
    # an exception is not retried, whatever the job's retries
    info = client.get("/v1/queue").json()
    assert info["queued"] == 0 and info["failed"] == 1


@pytest.mark.slow
def test_deletes_at_any_moment_tell_the_truth_with_a_worker_process(client, settings, tmp_path):
    """A worker process of its own; each job is deleted at a chosen moment from just
    after it was submitted (queued, or being taken) to after it ended."""
    import os
    import random
    import subprocess
    import sys
    import time

    quick = {"k": 2, "plan_seconds": 1.0, "plan_attempts": 5, "max_seconds": 10.0}
    env = {**os.environ, "PIGI_REDIS_URL": settings.redis_url, "OMP_NUM_THREADS": "1"}
    with open(tmp_path / "worker.log", "wb") as log:
        worker = subprocess.Popen(
            [sys.executable, "-m", "services.stack", "worker", "--queue", settings.queue],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    try:
        deadline = time.monotonic() + 60
        while client.get("/v1/queue").json()["workers"] < 1:
            assert worker.poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
        rng = random.Random(0)
        delays = [0.0, 0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 3.0]
        answers = {}
        for delay in rng.sample(delays, len(delays)):
            job = client.post("/v1/jobs", json={**BODY, "options": quick}).json()
            time.sleep(delay)
            answers[job["id"]] = (delay, client.delete(job["url"]))
            deadline = time.monotonic() + 60
            while not _ended(client.get(job["url"]).json()["state"]):
                assert time.monotonic() < deadline
                time.sleep(0.05)
        codes = []
        for job_id, (delay, answer) in answers.items():
            final = client.get(f"/v1/jobs/{job_id}").json()
            codes.append(answer.status_code)
            if answer.status_code == 200:
                assert final["state"] == "canceled", (delay, answer.json(), final)
            else:
                assert answer.status_code == 409, (delay, answer.text)
                assert final["state"] == "finished", (delay, final)
        assert 200 in codes and 409 in codes  # both sides of the race were exercised
    finally:
        worker.terminate()
        worker.wait(timeout=30)


def _ended(state: str) -> bool:
    return state in ("finished", "failed", "canceled", "stopped")
