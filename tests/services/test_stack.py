"""The whole stack as processes: Redis, renderer, scorer (a tiny model), planner API and
two workers under the supervisor; jobs with baseline and pigi; workers SIGKILLed mid-job
(restarted, their jobs retried: nothing lost); Redis stopped and started (its jobs kept);
compose matches.

One stack for the module (bringing it up costs seconds; the model a little more), and
small ones for Redis. The tests that start processes are marked slow (`make test-slow`);
the compose checks are not.
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path

import httpx
import pytest

from services.client import PlannerClient
from services.stack import commands
from services.stack.stack import (
    StackConfig,
    StackError,
    StackState,
    alive,
    down,
    start_service,
    state_file,
    stop_service,
    up,
)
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


def current(stack: StackState) -> StackState:
    """The stack as its supervisor records it now (pids change as it restarts processes)."""
    return StackState.read(state_file(Path(stack.dir)))


@pytest.mark.slow
def test_up_writes_the_pid_file_and_every_process_runs(stack):
    assert stack.scorer_url and stack.renderer_url and stack.planner_url
    recorded = json.loads(state_file(Path(stack.dir)).read_text())
    names = [p["name"] for p in recorded["processes"]]
    assert names == ["redis", "renderer", "scorer", "planner", "worker-1", "worker-2"]
    assert recorded["status"] == "up" and recorded["persist"]
    assert all(alive(p) for p in stack.processes) and alive(stack.supervisor)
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


def _kill_worker_of(stack: StackState, status) -> str:
    """SIGKILL the worker running the job (its name carries its pid); returns its name."""
    pid = int(re.search(r"-(\d+)-[0-9a-f]{4}$", status.progress.worker).group(1))
    victim = next(p for p in current(stack).processes if p.pid == pid)
    os.kill(victim.pid, signal.SIGKILL)
    return victim.name


def _restarts(stack: StackState) -> dict[str, int]:
    return {p.name: p.restarts for p in current(stack).processes}


def _wait_workers(c: PlannerClient, n: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while c.queue().workers != n or c.queue().workers_silent:
        assert time.monotonic() < deadline, c.queue()
        time.sleep(0.5)


LONG = PlanOptions(k=50, plan_seconds=20.0, plan_attempts=200, max_seconds=120.0)


@pytest.mark.slow
def test_a_killed_worker_is_restarted_and_without_retries_its_job_fails(stack):
    before = _restarts(stack)
    with PlannerClient(stack.planner_url) as c:
        job = c.submit(
            JobRequest(
                problem_set="table-to-fridge", seed=0, options={**LONG.model_dump(), "retries": 0}
            )
        )
        name = _kill_worker_of(stack, _wait_for_planning(c, job.id))
        status = c.wait(job.id, timeout=60, poll=0.5)
        assert status.state == "failed" and status.attempt == 1
        assert status.error.startswith("worker died"), status.error
        assert [f.reason for f in status.failed_attempts] == [status.error]
        # the supervisor put the pool back: two live workers, one restart counted
        assert _restarts(stack)[name] == before[name] + 1
        _wait_workers(c, 2)
        metrics = httpx.get(f"{stack.planner_url}/metrics").text
        assert f'pigi_stack_process_restarts_total{{process="{name}"}} {before[name] + 1}.0' in (
            metrics
        )
        job = c.submit(JobRequest(problem_set="table-to-fridge", seed=2, options=SMALL))
        assert c.wait(job.id, timeout=120).result.success


@pytest.mark.slow
def test_ten_jobs_two_workers_killed_nothing_lost(stack):
    """The finding: two SIGKILLs during ten jobs left no worker and seven jobs stranded.
    Now each killed worker is restarted and its job run again (retries 1, the default)."""
    options = PlanOptions(k=20, plan_seconds=5.0, plan_attempts=60, max_seconds=60.0)
    before = sum(_restarts(stack).values())
    killed: list[str] = []
    with PlannerClient(stack.planner_url) as c:
        ids = [
            c.submit(JobRequest(problem_set="table-to-fridge", seed=s, options=options)).id
            for s in range(10, 20)
        ]
        deadline = time.monotonic() + 120
        while len(killed) < 2 and time.monotonic() < deadline:
            for job_id in ids:
                status = c.status(job_id)
                if (
                    job_id not in killed
                    and status.state == "started"
                    and status.attempt == 1
                    and status.progress.stage == "planning"
                ):
                    _kill_worker_of(stack, status)
                    killed.append(job_id)
                    break
            time.sleep(0.3)
        assert len(killed) == 2
        done = [c.wait(job_id, timeout=300, poll=0.5) for job_id in ids]
        assert [s.state for s in done] == ["finished"] * 10, [(s.state, s.error) for s in done]
        retried = [s for s in done if s.attempt == 2]
        assert {s.id for s in retried} <= set(killed) and retried
        for s in retried:
            assert s.failed_attempts[0].reason.startswith("worker died")
        assert sum(_restarts(stack).values()) == before + 2
        _wait_workers(c, 2)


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
    """Last of the module's stack tests: it takes the scorer down for good (held down:
    the supervisor would restart it otherwise)."""
    scorer = stop_service(Path(stack.dir), "scorer", grace=10.0)
    assert not alive(scorer)
    deadline = time.monotonic() + 5
    while current(stack).process("scorer").state != "held":
        assert time.monotonic() < deadline
        time.sleep(0.1)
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
    assert not any(alive(p) for p in state.processes) and not alive(state.supervisor)


def _queue_only(directory: Path, persist: bool = True) -> StackConfig:
    """Redis and the planner API, no worker: jobs stay queued."""
    return StackConfig(
        dir=directory,
        workers=0,
        model=str(directory / "missing.pt"),
        redis_url=None,
        renderer=False,
        ports={"redis": 0, "planner": 0},
        persist=persist,
    )


def _wait_answering(c: PlannerClient, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            c.queue()
            return
        except Exception:
            assert time.monotonic() < deadline
            time.sleep(0.1)


@pytest.mark.slow
def test_queued_jobs_survive_a_restart_of_redis_and_of_the_stack(tmp_path):
    state = up(_queue_only(tmp_path))
    try:
        with PlannerClient(state.planner_url) as c:
            r = httpx.get(f"{state.planner_url}/readyz")
            assert r.status_code == 503 and "no live worker" in r.json()["detail"]
            ids = [
                c.submit(JobRequest(problem_set="table-to-fridge", seed=s, options=SMALL)).id
                for s in range(3)
            ]
            stop_service(tmp_path, "redis")
            start_service(tmp_path, "redis")
            _wait_answering(c)
            assert c.queue().queued == 3
            assert [c.status(i).state for i in ids] == ["queued"] * 3
    finally:
        down(tmp_path, grace=5.0)
    state = up(_queue_only(tmp_path))  # the same directory: the same append-only file
    try:
        with PlannerClient(state.planner_url) as c:
            assert c.queue().queued == 3 and c.status(ids[0]).request.seed == 0
    finally:
        down(tmp_path, grace=5.0)


@pytest.mark.slow
def test_without_persistence_a_restart_of_redis_loses_the_queue(tmp_path):
    state = up(_queue_only(tmp_path, persist=False))
    try:
        with PlannerClient(state.planner_url) as c:
            c.submit(JobRequest(problem_set="table-to-fridge", seed=0, options=SMALL))
            stop_service(tmp_path, "redis")
            start_service(tmp_path, "redis")
            _wait_answering(c)
            assert c.queue().queued == 0
    finally:
        down(tmp_path, grace=5.0)


@pytest.mark.slow
def test_up_fails_with_the_reason_when_a_service_cannot_start(tmp_path):
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a checkpoint")
    config = _queue_only(tmp_path)
    config.model = str(broken)
    config.env = {"HF_HUB_OFFLINE": "1"}
    with pytest.raises(StackError, match="scorer exited while starting"):
        up(config)
    assert not state_file(tmp_path).exists()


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
    # every service is restarted when it dies, as the local stack's supervisor does
    block = re.search(r"(?ms)^services:\n(.*?)(?=^\S)", config + "\nend\n").group(1)
    services = re.split(r"\n  (?=[a-z])", block)
    assert len(services) == 5, services
    assert all("restart: unless-stopped" in s for s in services), services
    # only the planner API is published; the rest talk on the compose network
    published = [s.split(":", 1)[0].strip() for s in services if "\n    ports:" in s]
    assert published == ["planner-api"], published
    # Scaling needs a worker without a fixed container name or host port.
    worker = re.split(r"\n  (?=[a-z])", config.split("\n  planner-worker:")[1])[0]
    assert "container_name" not in worker and "ports" not in worker


def test_the_scorer_takes_the_cores_the_workers_leave(tmp_path):
    """Beside N workers the scorer's torch gets the machine's other cores, one at least,
    unless PIGI_SCORER_THREADS is set; without a model nothing is set."""
    from services.stack.stack import SCORER_THREADS_ENV, _plan, scorer_threads

    assert scorer_threads(2, cpus=2) == 1 and scorer_threads(1, cpus=2) == 1
    assert scorer_threads(4, cpus=16) == 12
    model = tmp_path / "model.pt"
    model.write_bytes(b"")
    ports = {"redis": 0, "planner": 0, "scorer": 0}

    def planned(env: dict, model_path: Path, workers: int = 3) -> dict:
        config = StackConfig(
            dir=tmp_path, workers=workers, model=str(model_path), redis_url=None,
            renderer=False, ports=ports,
        )  # fmt: skip
        _plan(config, tmp_path, env)
        return env

    expected = str(scorer_threads(3))
    assert planned({}, model)[SCORER_THREADS_ENV] == expected
    assert planned({SCORER_THREADS_ENV: "5"}, model)[SCORER_THREADS_ENV] == "5"
    assert SCORER_THREADS_ENV not in planned({}, tmp_path / "missing.pt")
