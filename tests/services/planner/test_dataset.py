"""`pigi generate`: a tiny run, resuming, crash records, label agreement, the test range."""

import gzip
import json
import subprocess
import sys

import pytest

from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset import generate as generation
from services.planner.dataset import store
from services.planner.dataset.generate import GenerateConfig, generate
from services.planner.dataset.labels import label_problem, relevant_objects, touches_irrelevant
from services.planner.dataset.seeds import TEST_SEED_START, SeedRangeError, parse_seeds
from services.planner.problems import generate_problem
from shared.schemas import TaskPlan
from shared.schemas.dataset import LabelSource, ProblemRecord, RecordStatus
from shared.schemas.outcome import AttemptStatus

QUICK = PlannerConfig.from_options(k=20, max_seconds=60.0)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Three problems labelled by two worker processes (slow tests only)."""
    out = tmp_path_factory.mktemp("data")
    config = GenerateConfig(problem_set="table-to-fridge", planner=QUICK, workers=2)
    summary = generate(config, [0, 1, 2], out, progress=False)
    return out, config, summary


@pytest.mark.slow
def test_tiny_run_writes_valid_records_and_a_summary(tiny):
    out, _, summary = tiny
    records = list(store.read(out))
    assert sorted(r.seed for r in records) == [0, 1, 2]
    with gzip.open(out / "problems.jsonl.gz", "rt") as lines:
        assert len([line for line in lines if line.strip()]) == 3
    for record in records:
        assert record.problem.seed == record.seed
        if record.status == RecordStatus.SOLVED:
            positives = [p for p in record.plans if p.label == 1]
            assert [p.plan for p in positives] == [record.solution]
        assert all(p.label in (0, 1, None) for p in record.plans)
    written = json.loads((out / "summary.json").read_text())
    assert written["problems"] == 3 == summary["problems"]
    assert written["positives"] + written["negatives"] + written["unlabelled"] == written["plans"]
    assert written["last_run"]["code_version"]


@pytest.mark.slow
def test_rerun_resumes_without_redoing_work(tiny):
    out, config, _ = tiny
    before = (out / "problems.jsonl.gz").read_bytes()
    summary = generate(config, [0, 1, 2], out, progress=False)
    assert (out / "problems.jsonl.gz").read_bytes() == before
    assert summary["last_run"]["seeds_done_before"] == 3


@pytest.mark.slow
def test_labels_agree_with_a_fresh_refinement(tiny):
    """Each problem labelled again in a fresh process gives the same labels."""
    out, _, _ = tiny
    record = next(r for r in store.read(out) if r.seed == 1)
    code = (
        "import sys, json\n"
        "from services.planner.batch_sorted import PlannerConfig\n"
        "from services.planner.dataset.labels import label_problem\n"
        "from services.planner.problems import generate_problem\n"
        "r = label_problem(generate_problem('table-to-fridge', 1), 'paper',"
        " PlannerConfig.from_options(k=20, max_seconds=60.0))\n"
        "print(json.dumps([[p.plan, p.label] for p in r.plans]))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.splitlines()[-1]) == [[p.plan, p.label] for p in record.plans]


def test_clean_labels_refine_every_plan_up_to_the_solution_rank_plus_the_margin():
    """Every candidate up to the solution's rank plus the margin is labelled by a
    refinement of its own; the rest keep the paper's labels."""
    record = label_problem(generate_problem("table-to-fridge", 3), "refined", QUICK, margin=2)
    assert record.status == RecordStatus.SOLVED
    ranked = [p.plan for p in record.plans]
    reach = ranked.index(record.solution) + 1 + 2
    for entry in record.plans[:reach]:
        if entry.plan == record.solution:
            assert entry.source == LabelSource.SOLUTION and entry.label == 1
            continue
        assert entry.source == LabelSource.REFINED
        assert entry.label == (1 if entry.outcome == AttemptStatus.SUCCESS else 0)
        assert entry.label == 1 or entry.reason
    # What each failure blamed is kept as a value beside its text (the planner's demotion).
    failures = [p for p in record.plans[:reach] if p.label == 0 and p.outcome != "success"]
    assert failures and all(p.colliding == [] or p.failed_action is not None for p in failures)
    assert any(p.colliding for p in failures)
    assert all(not p.colliding for p in record.plans if p.label == 1)
    assert all(p.source != LabelSource.REFINED for p in record.plans[reach:])
    assert all(p.label == p.paper_label for p in record.plans[reach:])


def _solved(problem, labels, *args, **kwargs) -> ProblemRecord:
    """A stand-in for `label_problem` in tests of which seeds get labelled (not how)."""
    return ProblemRecord(
        problem_set=problem.problem_set,
        seed=problem.seed,
        labels=labels,
        status=RecordStatus.SOLVED,
        problem=problem,
    )


def test_a_crash_is_recorded_and_the_rest_goes_on(tmp_path, monkeypatch):
    def flaky(problem, *args, **kwargs):
        if problem.seed == 1:
            raise RuntimeError("simulated sampler bug")
        return _solved(problem, *args, **kwargs)

    monkeypatch.setattr(generation, "label_problem", flaky)
    config = GenerateConfig(problem_set="table-to-fridge", planner=QUICK, workers=0)
    generate(config, [0, 1, 2], tmp_path, progress=False)
    records = {r.seed: r for r in store.read(tmp_path)}
    assert sorted(records) == [0, 1, 2]
    assert records[1].status == RecordStatus.CRASHED
    assert "simulated sampler bug" in records[1].reason
    assert records[0].status != RecordStatus.CRASHED


def test_retry_labels_timed_out_seeds_again_and_keeps_the_rest(tmp_path, monkeypatch):
    monkeypatch.setattr(generation, "label_problem", _solved)

    def record(seed, status):
        return ProblemRecord(
            problem_set="table-to-fridge", seed=seed, labels="paper", status=status
        )

    store.append(tmp_path, record(0, RecordStatus.SOLVED))
    store.append(tmp_path, record(1, RecordStatus.TIMEOUT))
    store.append(tmp_path, record(2, RecordStatus.UNSOLVED))
    config = GenerateConfig(problem_set="table-to-fridge", planner=QUICK, workers=0)
    generate(config, [0, 1, 2], tmp_path, progress=False)  # nothing to do
    assert [r.status for r in store.read(tmp_path)][1] == RecordStatus.TIMEOUT
    generate(config, [0, 1, 2], tmp_path, progress=False, retry=frozenset({RecordStatus.TIMEOUT}))
    records = list(store.read(tmp_path))
    assert [r.seed for r in records] == [0, 2, 1]  # one record per seed, the new one last
    assert records[2].status != RecordStatus.TIMEOUT and records[2].problem is not None
    assert records[1].status == RecordStatus.UNSOLVED and records[1].problem is None


def test_stale_records_are_labelled_again_and_current_ones_kept(tmp_path, monkeypatch):
    """A record whose problem the generator no longer makes for its seed (the generator
    changed since) is labelled again with `stale`; one it still makes stays."""
    monkeypatch.setattr(generation, "label_problem", _solved)
    current = generate_problem("table-to-fridge", 0)
    old = generate_problem("table-to-fridge", 3).model_copy(update={"seed": 1})
    for problem in (current, old):
        unsolved = _solved(problem, "paper").model_copy(update={"status": RecordStatus.UNSOLVED})
        store.append(tmp_path, unsolved)
    config = GenerateConfig(problem_set="table-to-fridge", planner=QUICK, workers=0)
    generate(config, [0, 1], tmp_path, progress=False, stale=True)
    records = list(store.read(tmp_path))
    assert [r.seed for r in records] == [0, 1]
    assert records[0].status == RecordStatus.UNSOLVED  # kept as it was
    assert records[1].status == RecordStatus.SOLVED  # labelled again,
    assert records[1].problem == generate_problem("table-to-fridge", 1)  # for today's problem


def test_a_cut_off_last_record_is_skipped(tmp_path):
    for seed in range(3):
        record = ProblemRecord(
            problem_set="table-to-fridge",
            seed=seed,
            labels="paper",
            status=RecordStatus.CRASHED,
            reason="x" * 200,  # long enough that cutting 40 bytes leaves a partial member
        )
        store.append(tmp_path / "whole", record)
    data = (tmp_path / "whole" / "problems.jsonl.gz").read_bytes()
    (tmp_path / "problems.jsonl.gz").write_bytes(data[:-40])
    assert [r.seed for r in store.read(tmp_path / "whole")] == [0, 1, 2]
    assert [r.seed for r in store.read(tmp_path)] == [0, 1]


def test_generation_refuses_test_seeds():
    with pytest.raises(SeedRangeError, match="reserved for evaluation"):
        parse_seeds(f"{TEST_SEED_START - 1}:", 5)
    assert parse_seeds("0:", 3) == [0, 1, 2]
    assert parse_seeds("10:40", 5) == [10, 11, 12, 13, 14]
    assert parse_seeds("3,5,8", 10) == [3, 5, 8]


def test_cli_refuses_test_seeds(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.cli.main",
            "generate",
            "--problem-set",
            "table-to-fridge",
            "--n",
            "2",
            "--seeds",
            f"{TEST_SEED_START}:",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert "reserved for evaluation" in done.stderr


def test_irrelevant_objects_are_those_the_goal_cannot_need():
    problem = generate_problem("fridge-to-fridge", 3)
    relevant = relevant_objects(problem)
    item, target = problem.goal[0].args
    assert {item, target} <= relevant
    for door in problem.scene.door_names():
        assert door in relevant  # both fridges matter: the item starts in one
    plan = TaskPlan.parse(f"pick({item}) place({item}, {target})")
    assert not touches_irrelevant(plan, relevant)


def test_label_noise_is_told_apart_by_the_papers_source():
    """Before the solution's rank a paper negative was attempted and failed; after it, it
    was an irrelevant-object negative; a paper-unlabelled plan counts apart."""
    from services.planner.dataset.summary import summarise
    from shared.schemas.dataset import LabelledPlan

    def plan(text, label, paper, source=LabelSource.REFINED):
        return LabelledPlan(plan=text, label=label, paper_label=paper, source=source)

    record = ProblemRecord(
        problem_set="table-to-fridge",
        seed=0,
        labels="refined",
        status=RecordStatus.SOLVED,
        solution="c",
        plans=[
            plan("a", 1, 0),  # attempted, failed in the run, refines on its own: noise
            plan("b", 0, 0),
            plan("c", 1, 1, LabelSource.SOLUTION),
            plan("d", 1, 0),  # irrelevant-object negative that refines
            plan("e", 0, None),
        ],
    )
    noise = summarise([record])["label_noise_by_paper_source"]
    assert noise["refinement-failed"] == {"refined_again": 2, "feasible": 1, "share_feasible": 0.5}
    assert noise["irrelevant-object"]["share_feasible"] == 1.0
    assert noise["unattempted"] == {"refined_again": 1, "feasible": 0, "share_feasible": 0.0}


def test_labels_take_the_whole_budget_whatever_the_planners_first_draws():
    """A plan out of a short first try is no label: labelling ignores `first_draws`."""
    from dataclasses import replace

    problem = generate_problem("table-to-fridge", 3)
    plain = label_problem(problem, "paper", QUICK)
    short = label_problem(problem, "paper", replace(QUICK, first_draws=2))
    assert [(p.plan, p.label) for p in short.plans] == [(p.plan, p.label) for p in plain.plans]
