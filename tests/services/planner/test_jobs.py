"""The planning job and the worker, against a real (embedded) Redis."""

from __future__ import annotations

import json

import pytest
from rq import Queue
from rq.serializers import JSONSerializer

from services.planner.jobs import JOB_FUNCTION, run_plan
from services.planner.worker import connect, make_worker
from shared.schemas.jobs import JobProgress, JobRequest, JobResult, PlanOptions
from shared.schemas.outcome import PlannerName

SMALL = {"k": 10, "plan_seconds": 3.0, "plan_attempts": 20, "max_seconds": 60.0}


def payload(**request) -> dict:
    return {"request": JobRequest(**request).model_dump(mode="json", exclude_none=True)}


def test_request_needs_exactly_one_problem():
    with pytest.raises(ValueError, match="problem_set"):
        JobRequest(problem_set="table-to-fridge")
    from services.planner.problems import generate_problem

    problem = generate_problem("table-to-fridge", 2)
    with pytest.raises(ValueError, match="not both"):
        JobRequest(problem=problem, problem_set="table-to-fridge", seed=2)


def test_run_plan_outside_a_worker_returns_a_json_result():
    out = run_plan(payload(problem_set="table-to-fridge", seed=2, options=SMALL))
    result = JobResult.model_validate(out)
    assert result.success and result.planner == "baseline"
    assert result.solution.statistics.success
    assert not result.scorer_unavailable


def test_pigi_without_a_scorer_falls_back_flagged():
    out = run_plan(payload(problem_set="table-to-fridge", seed=2, planner="pigi", options=SMALL))
    result = JobResult.model_validate(out)
    assert result.planner == "pigi" and result.scorer_unavailable and result.success


def test_worker_runs_jobs_as_json_and_reports_progress(redis_url):
    conn = connect(redis_url)
    queue = Queue("t-jobs", connection=conn, serializer=JSONSerializer)
    ok = queue.enqueue(JOB_FUNCTION, payload(problem_set="table-to-fridge", seed=2, options=SMALL))
    bad = queue.enqueue(JOB_FUNCTION, payload(problem_set="no-such-set", seed=1))
    make_worker(redis_url, ["t-jobs"]).work(burst=True, with_scheduler=False)
    ok.refresh()
    assert ok.get_status() == "finished"
    result = JobResult.model_validate(ok.return_value())
    assert result.success and result.worker
    progress = JobProgress.model_validate(ok.meta["progress"])
    assert progress.stage == "done" and progress.attempts_done == result.attempts
    assert progress.last_attempt == result.solution.statistics.attempts[-1]
    assert progress.last_attempt.success
    bad.refresh()
    assert bad.get_status() == "failed"
    assert "no-such-set" in bad.latest_result().exc_string
    # the payload crossed as JSON, not pickle (a pickle holds the same text, but is no JSON)
    raw = __import__("zlib").decompress(conn.hget(ok.key, "data"))
    function, _, args, _ = json.loads(raw)
    assert function == "services.planner.jobs.run_plan"
    assert args[0]["request"]["problem_set"] == "table-to-fridge"


def test_oracle_job_refines_only_the_labelled_plan():
    feasible = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"
    from tests.builders import one_fridge_problem

    out = run_plan(
        payload(
            problem=one_fridge_problem(), planner="oracle", labels={feasible: 1.0}, options=SMALL
        )
    )
    result = JobResult.model_validate(out)
    assert result.planner == "oracle"
    assert result.solution.statistics.attempts[0].plan == feasible


def test_oracle_needs_labels():
    with pytest.raises(ValueError, match="labels"):
        JobRequest(problem_set="table-to-fridge", seed=1, planner="oracle")


def test_the_papers_baseline_is_a_job_planner_without_the_precheck():
    from services.planner.jobs import _scorer, planner_config

    request = JobRequest(problem_set="table-to-fridge", seed=1, planner="baseline-paper")
    assert request.planner == PlannerName.BASELINE_PAPER
    assert _scorer(request, {}).name == "baseline-paper"
    assert planner_config(request, {"max_seconds": 60.0}).precheck is False
    assert planner_config(request, {}).max_seconds is None
    forced = request.model_copy(update={"options": PlanOptions(precheck=True)})
    assert planner_config(forced, {}).precheck is True
    assert planner_config(JobRequest(problem_set="table-to-fridge", seed=1), {}).precheck
    with pytest.raises(ValueError, match="planner"):
        JobRequest(problem_set="table-to-fridge", seed=1, planner="nope")
