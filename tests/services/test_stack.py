"""The whole stack as processes: Redis, renderer, scorer (a tiny model), planner API and
two workers; jobs with baseline and pigi; a worker SIGKILLed mid-job; compose matches.

One stack for the module (bringing it up costs seconds; the model a little more).
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path

import pytest

from services.client import PlannerClient
from services.stack import commands
from services.stack.stack import StackConfig, alive, down, state_file, up
from shared.schemas.jobs import JobRequest, PlanOptions

ROOT = Path(__file__).resolve().parents[2]
SMALL = PlanOptions(k=10, plan_seconds=3.0, plan_attempts=20, max_seconds=60.0)


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    """A checkpoint trained for one epoch on four problems (stand-in labels): it loads and
    scores, which is all the stack needs; its quality is the scorer tests' business."""
    from services.scorer.train import TrainConfig, train
    from tests.builders import tiny_dataset

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    data = tiny_dataset(tmp_path_factory.mktemp("data") / "table-to-fridge", n_problems=4, k=8)
    out = tmp_path_factory.mktemp("models") / "tiny.pt"
    train(
        TrainConfig(
            datasets=[str(data)],
            out=str(out),
            epochs=1,
            batch_problems=2,
            progress=False,
            device="cpu",
            threads=1,
            model={"d_model": 16, "d_ff": 32, "cnn_channels": (4, 8, 8, 8), "dropout": 0.0},
        )
    )
    return out


@pytest.fixture(scope="module")
def stack(tiny_model, tmp_path_factory):
    directory = tmp_path_factory.mktemp("stack")
    config = StackConfig(
        dir=directory,
        workers=2,
        model=str(tiny_model),
        redis_url=None,
        ports={"redis": 0, "renderer": 0, "scorer": 0, "planner": 0},
        timeout=150.0,
        env={"OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"},
    )
    state = up(config)
    yield state
    down(directory, grace=5.0)


def test_up_writes_the_pid_file_and_every_process_runs(stack):
    assert stack.scorer_url and stack.renderer_url and stack.planner_url
    recorded = json.loads(state_file(Path(stack.dir)).read_text())
    names = [p["name"] for p in recorded["processes"]]
    assert names == ["redis", "renderer", "scorer", "planner", "worker-1", "worker-2"]
    assert all(alive(p) for p in stack.processes)
    with PlannerClient(stack.planner_url) as c:
        assert c.queue().workers == 2


def test_baseline_and_pigi_jobs_through_the_stack(stack):
    with PlannerClient(stack.planner_url) as c:
        ids = {
            planner: c.submit(
                JobRequest(problem_set="table-to-fridge", seed=2, planner=planner, options=SMALL)
            ).id
            for planner in ("baseline", "pigi")
        }
        done = {planner: c.wait(job_id, timeout=120) for planner, job_id in ids.items()}
        for planner, status in done.items():
            assert status.state == "finished", (planner, status.error)
            assert status.result.planner == planner and status.result.success
            assert not status.result.scorer_unavailable  # pigi reached the scorer
        workers = {s.result.worker for s in done.values()}
        assert all(workers)
        solution = c.solution(ids["pigi"])
        from services.planner.validator import validate

        validate(solution)


def test_a_killed_worker_fails_its_job_with_a_reason(stack):
    slow = PlanOptions(k=50, plan_seconds=20.0, plan_attempts=200, max_seconds=120.0)
    with PlannerClient(stack.planner_url) as c:
        job = c.submit(JobRequest(problem_set="table-to-fridge", seed=0, options=slow))
        deadline = time.monotonic() + 60
        status = c.status(job.id)
        while status.progress.stage != "planning" and time.monotonic() < deadline:
            time.sleep(0.1)
            status = c.status(job.id)
        assert status.state == "started", status
        pid = int(re.search(r"-(\d+)-[0-9a-f]{4}$", status.progress.worker).group(1))
        victim = next(p for p in stack.processes if p.pid == pid)
        os.kill(victim.pid, signal.SIGKILL)
        status = c.wait(job.id, timeout=60, poll=0.5)
        assert status.state == "failed"
        assert status.error.startswith("worker died"), status.error
        # the surviving worker still takes jobs
        job = c.submit(JobRequest(problem_set="table-to-fridge", seed=2, options=SMALL))
        assert c.wait(job.id, timeout=120).result.success


def test_down_stops_everything(tiny_model, tmp_path):
    config = StackConfig(
        dir=tmp_path,
        workers=1,
        model=str(tmp_path / "missing.pt"),  # no model: no scorer, the stack still comes up
        redis_url=None,
        renderer=False,
        ports={"redis": 0, "planner": 0},
    )
    state = up(config)
    assert state.scorer_url is None
    assert [p.name for p in state.processes] == ["redis", "planner", "worker-1"]
    with PlannerClient(state.planner_url) as c:
        job = c.submit(
            JobRequest(problem_set="table-to-fridge", seed=2, planner="pigi", options=SMALL)
        )
        result = c.wait(job.id, timeout=120).result
        assert result.scorer_unavailable and result.success
    down(tmp_path, grace=5.0)
    assert not state_file(tmp_path).exists()
    assert not any(alive(p) for p in state.processes)


def compose_commands() -> dict[str, list[str]]:
    """service -> command, from docker-compose.yml (commands are one-line JSON arrays)."""
    out, service = {}, None
    for line in (ROOT / "docker-compose.yml").read_text().splitlines():
        m = re.match(r"^  ([a-z][\w-]*):\s*$", line)
        if m:
            service = m.group(1)
        m = re.match(r"^    command:\s*(\[.*\])\s*$", line)
        if m and service:
            out[service] = json.loads(m.group(1))
    return out


def test_compose_runs_the_same_commands_as_the_local_stack():
    compose = compose_commands()
    assert set(compose) == set(commands.SERVICES)
    local = {
        "renderer": commands.renderer_command("0.0.0.0", 8003),
        "scorer": commands.scorer_command(
            "0.0.0.0", 8004, "models/table-to-fridge.pt", "http://renderer:8003"
        ),
        "planner": commands.planner_command("0.0.0.0", 8002),
        "worker": commands.worker_command(),
    }
    for name, cmd in local.items():
        assert compose[name] == ["python", *cmd[1:]], name
    assert compose["redis"][0] == "redis-server"
    text = (ROOT / "docker-compose.yml").read_text()
    assert "PIGI_REDIS_URL: redis://redis:6379/0" in text
    assert "PIGI_PLANNER_SCORER_URL: http://scorer:8004" in text
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert '"services.stack"' in dockerfile
