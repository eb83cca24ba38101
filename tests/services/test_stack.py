"""The whole stack as processes: Redis, renderer, scorer (a tiny model), planner API and
two workers; jobs with baseline and pigi; a worker SIGKILLed mid-job; compose matches.

One stack for the module (bringing it up costs seconds; the model a little more). The
tests that start processes are marked slow (`make test-slow`); the compose checks are not.
"""

from __future__ import annotations

import contextlib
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


@pytest.mark.slow
def test_up_writes_the_pid_file_and_every_process_runs(stack):
    assert stack.scorer_url and stack.renderer_url and stack.planner_url
    recorded = json.loads(state_file(Path(stack.dir)).read_text())
    names = [p["name"] for p in recorded["processes"]]
    assert names == ["redis", "renderer", "scorer", "planner", "worker-1", "worker-2"]
    assert all(alive(p) for p in stack.processes)
    with PlannerClient(stack.planner_url) as c:
        assert c.queue().workers == 2


@pytest.mark.slow
def test_ten_jobs_over_http_all_finish_and_validate(stack):
    """Five problems, each planned with baseline and pigi, on two workers."""
    from services.planner.validator import validate

    with PlannerClient(stack.planner_url) as c:
        ids = {
            (seed, planner): c.submit(
                JobRequest(problem_set="table-to-fridge", seed=seed, planner=planner, options=SMALL)
            ).id
            for seed in range(2, 7)
            for planner in ("baseline", "pigi")
        }
        assert len(set(ids.values())) == 10
        done = {key: c.wait(job_id, timeout=300) for key, job_id in ids.items()}
        for (seed, planner), status in done.items():
            assert status.state == "finished", (seed, planner, status.error)
            assert status.result.planner == planner
            assert not status.result.scorer_unavailable  # pigi reached the scorer
            if status.result.success:
                validate(c.solution(status.id))
        assert sum(s.result.success for s in done.values()) >= 8
        assert all(s.result.worker for s in done.values())
        listed = {j.id for j in c.jobs(limit=100).jobs if j.state == "finished"}
        assert set(ids.values()) <= listed


@pytest.mark.slow
def test_a_running_job_is_canceled_with_its_reason(stack):
    slow = PlanOptions(k=50, plan_seconds=5.0, plan_attempts=200, max_seconds=120.0)
    with PlannerClient(stack.planner_url) as c:
        job = c.submit(JobRequest(problem_set="fridge-to-fridge", seed=1, options=slow))
        _wait_for_planning(c, job.id)
        asked = c.cancel(job.id)
        assert asked.state == "started" and asked.cancel_requested
        status = c.wait(job.id, timeout=60, poll=0.25)
        assert status.state == "canceled", status
        assert "canceled on request while running" in status.error
        assert job.id in {j.id for j in c.jobs().jobs if j.state == "canceled"}


def _wait_for_planning(c: PlannerClient, job_id: str):
    deadline = time.monotonic() + 60
    status = c.status(job_id)
    while status.progress.stage != "planning" and time.monotonic() < deadline:
        time.sleep(0.1)
        status = c.status(job_id)
    assert status.state == "started", status
    return status


@pytest.mark.slow
def test_a_killed_worker_fails_its_job_with_a_reason(stack):
    slow = PlanOptions(k=50, plan_seconds=20.0, plan_attempts=200, max_seconds=120.0)
    with PlannerClient(stack.planner_url) as c:
        job = c.submit(JobRequest(problem_set="table-to-fridge", seed=0, options=slow))
        status = _wait_for_planning(c, job.id)
        pid = int(re.search(r"-(\d+)-[0-9a-f]{4}$", status.progress.worker).group(1))
        victim = next(p for p in stack.processes if p.pid == pid)
        os.kill(victim.pid, signal.SIGKILL)
        status = c.wait(job.id, timeout=60, poll=0.5)
        assert status.state == "failed"
        assert status.error.startswith("worker died"), status.error
        # the surviving worker still takes jobs
        job = c.submit(JobRequest(problem_set="table-to-fridge", seed=2, options=SMALL))
        assert c.wait(job.id, timeout=120).result.success


@pytest.mark.slow
def test_evaluate_via_http_runs_through_the_worker_pool(stack, tmp_path):
    from services.evaluation.run import EvaluateConfig, evaluate
    from services.planner.batch_sorted import PlannerConfig

    config = EvaluateConfig(
        problem_set="table-to-fridge",
        n=1,
        out=tmp_path,
        planners=("baseline", "oracle"),
        via="http",
        planner_url=stack.planner_url,
        planner=PlannerConfig.from_options(
            k=10, plan_seconds=3.0, plan_attempts=20, max_seconds=60.0
        ),
    )
    rows = evaluate(config, progress=False)
    assert {r["planner"] for r in rows} == {"baseline", "oracle"}
    assert all(r["via"] == "http" for r in rows)
    assert all(r["valid"] is True for r in rows if r["success"])


@pytest.mark.slow
def test_a_pigi_job_falls_back_when_the_scorer_stops(stack):
    """Last of the module's stack tests: it takes the scorer down for good."""
    scorer = next(p for p in stack.processes if p.name == "scorer")
    os.kill(scorer.pid, signal.SIGTERM)
    deadline = time.monotonic() + 20
    while alive(scorer) and time.monotonic() < deadline:
        with contextlib.suppress(ChildProcessError):  # our child: collect it, no zombie
            os.waitpid(scorer.pid, os.WNOHANG)
        time.sleep(0.1)
    assert not alive(scorer)
    with PlannerClient(stack.planner_url) as c:
        job = c.submit(
            JobRequest(problem_set="table-to-fridge", seed=2, planner="pigi", options=SMALL)
        )
        status = c.wait(job.id, timeout=180)
        assert status.state == "finished", status.error
        assert status.result.scorer_unavailable and status.result.success


@pytest.mark.slow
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


COMPOSE_NAMES = {"planner-api": "planner", "planner-worker": "worker"}


def test_compose_runs_the_same_commands_as_the_local_stack():
    compose = compose_commands()
    assert {COMPOSE_NAMES.get(name, name) for name in compose} == set(commands.SERVICES)
    local = {
        "renderer": commands.renderer_command("0.0.0.0", 8003),
        "scorer": commands.scorer_command(
            "0.0.0.0", 8004, "models/fridges.pt", "http://renderer:8003"
        ),
        "planner-api": commands.planner_command("0.0.0.0", 8002),
        "planner-worker": commands.worker_command(),
    }
    for name, cmd in local.items():
        assert compose[name] == ["python", *cmd[1:]], name
    assert compose["redis"][0] == "redis-server"
    text = (ROOT / "docker-compose.yml").read_text()
    assert "PIGI_REDIS_URL: redis://redis:6379/0" in text
    assert "PIGI_PLANNER_SCORER_URL: http://scorer:8004" in text
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert '"services.stack"' in dockerfile


def _compose_client() -> list[str] | None:
    """`docker compose` (the v2 plugin) or `docker-compose` (v1), whichever works here."""
    import shutil
    import subprocess

    for cmd in (["docker", "compose"], ["docker-compose"]):
        if shutil.which(cmd[0]) is None:
            continue
        probe = subprocess.run([*cmd, "version"], capture_output=True, text=True)
        if probe.returncode == 0:
            return cmd
    return None


def test_compose_file_is_valid_and_scales_workers():
    """What `docker compose config` says of the file, where a compose client exists (there
    is no Docker engine here, but the client validates without one)."""
    import subprocess

    client = _compose_client()
    if client is None:
        pytest.skip("no docker compose client on this machine")
    run = subprocess.run(
        [*client, "-f", str(ROOT / "docker-compose.yml"), "config"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr
    config = run.stdout
    for name in ("redis:", "renderer:", "scorer:", "planner-api:", "planner-worker:"):
        assert f"  {name}" in config, name
    assert "service_healthy" in config and "appendonly" in config
    # Scaling needs a worker without a fixed container name or host port.
    worker = re.split(r"\n  (?=[a-z])", config.split("\n  planner-worker:")[1])[0]
    assert "container_name" not in worker and "ports" not in worker
