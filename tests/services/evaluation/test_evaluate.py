"""`pigi evaluate`: rows per (problem, planner), oracle labels from the baseline's run,
resumption, the summary's arithmetic, and the files a reader looks at."""

from __future__ import annotations

import json

import pytest

from services.evaluation.diagnosis import explain
from services.evaluation.report import summarise, write
from services.evaluation.run import EvaluateConfig, evaluate, read_rows
from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset.seeds import TEST_SEED_START


def _row(seed: int, planner: str, total: float, fps: int, success: bool = True) -> dict:
    return {
        "problem_set": "table-to-fridge",
        "seed": seed,
        "planner": planner,
        "success": success,
        "valid": True if success else None,
        "total_seconds": total,
        "task_planning_seconds": 0.2,
        "scoring_seconds": 0.1 if planner == "pigi" else 0.0,
        "refinement_seconds": total - 0.3,
        "infeasible_refined": fps if success else None,
        "solution_score": 0.9 if planner == "pigi" else 1.0,
    }


def test_summary_cuts_and_targets():
    rows = [
        _row(1, "baseline", 10.0, 5),
        _row(1, "pigi", 2.0, 1),
        _row(1, "oracle", 1.0, 0),
        _row(2, "baseline", 30.0, 9),
        _row(2, "pigi", 4.0, 0),
        _row(2, "oracle", 3.0, 0),
        _row(3, "baseline", 99.0, 9),  # pigi and oracle missing: left out of the comparison
    ]
    s = summarise(rows, ["baseline", "pigi", "oracle"])
    assert s["problems"] == 2 and s["seeds"] == [1, 2]
    assert s["planners"]["baseline"]["total_seconds"]["mean"] == pytest.approx(20.0)
    assert s["cuts"]["pigi_vs_baseline_mean"] == pytest.approx(1 - 3.0 / 20.0)
    assert s["cuts"]["pigi_over_oracle_mean"] == pytest.approx(1.5)
    assert s["targets"] == {
        "all_planners_solve_every_problem": True,
        "pigi_cuts_mean_by_80_percent": True,
        "pigi_mean_within_1.5x_oracle": True,
        "pigi_median_false_positives_at_most_1": True,
    }
    rows[1] = _row(1, "pigi", 9.0, 4, success=False)
    rows[4] = {**_row(2, "pigi", 25.0, 3), "solution_score": 0.2}  # refined late
    s = summarise(rows, ["baseline", "pigi", "oracle"])
    assert not s["targets"]["all_planners_solve_every_problem"]
    assert not s["targets"]["pigi_cuts_mean_by_80_percent"]
    d = s["diagnosis"]
    assert d["unsolved"] == [{"seed": 1, "planner": "pigi", "plans_refined": None,
                              "total_seconds": 9.0}]  # fmt: skip
    assert d["pigi"]["deferred_seeds"] == [2]
    assert d["pigi"]["deferred_time_share"] == pytest.approx(25.0 / 34.0)
    assert s["solved_by_all"]["problems"] == 1  # seed 1: pigi failed
    assert s["solved_by_all"]["cuts"]["pigi_vs_baseline_mean"] == pytest.approx(1 - 25.0 / 30.0)
    assert d["pigi"]["slower_by_order"] == [] and d["pigi"]["slower_otherwise"] == []
    why = "\n".join(explain(s))
    assert "pigi on 1" in why and "On 1 problems (2)" in why and "Missed:" in why


def test_a_small_evaluation_writes_its_files_and_resumes(tmp_path):
    config = EvaluateConfig(
        problem_set="table-to-fridge",
        n=1,
        out=tmp_path,
        planners=("oracle", "baseline"),
        planner=PlannerConfig.from_options(k=10, plan_attempts=20, max_seconds=60.0),
    )
    rows = evaluate(config, progress=False)
    assert sorted(r["planner"] for r in rows) == ["baseline", "oracle"]
    assert {r["seed"] for r in rows} == {TEST_SEED_START}  # only the test range
    base = next(r for r in rows if r["planner"] == "baseline")
    oracle = next(r for r in rows if r["planner"] == "oracle")
    labels = json.loads((tmp_path / "oracle_labels.json").read_text())["labels"]
    known = labels[f"table-to-fridge:{TEST_SEED_START}"]
    if base["success"]:
        assert known[base["plan"]] == 1.0 and base["valid"] is True
        # the oracle refines known-feasible plans first: nothing infeasible before them
        assert oracle["plans_refined"] <= 1 + sum(v == 1.0 for v in known.values())
    assert all(v in (0.0, 1.0) for v in known.values())
    # a rerun has nothing left to do
    assert evaluate(config, progress=False) == rows
    assert len(read_rows(tmp_path / "results.jsonl")) == 2

    summary = write("table-to-fridge", rows, ["baseline", "oracle"], tmp_path, "pigi evaluate ...")
    assert summary["problems"] == 1
    text = (tmp_path / "summary.md").read_text()
    assert "| baseline |" in text and "| oracle |" in text and "pigi evaluate ..." in text
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results["problems"][str(TEST_SEED_START)]) == {"baseline", "oracle"}
    for png in ("runtime.png", "false_positives.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"


def test_cli_refuses_bad_input(capsys):
    from services.cli.main import main

    assert main(["evaluate", "--problem-set", "nope", "--out", "x"]) == 2
    assert "--problem-set" in capsys.readouterr().err
    assert main(["evaluate", "--problem-set", "table-to-fridge", "--planners", "pigi",
                 "--out", "x"]) == 2  # fmt: skip
    assert "--model" in capsys.readouterr().err
    assert main(["evaluate", "--problem-set", "table-to-fridge", "--via", "http",
                 "--out", "x"]) == 2  # fmt: skip
    assert "--planner-url" in capsys.readouterr().err
    assert main(["evaluate", "--problem-set", "table-to-fridge", "--planners",
                 "baseline-paper,nope", "--out", "x"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "'nope'" in err and "baseline-paper" in err


def test_each_planner_runs_with_its_own_precheck_and_the_shared_budgets(tmp_path):
    config = EvaluateConfig(
        problem_set="table-to-fridge",
        n=1,
        out=tmp_path,
        planners=("baseline", "baseline-paper"),
        planner=PlannerConfig.from_options(k=10, plan_attempts=20, max_seconds=60.0),
    )
    paper, base = config.planner_config("baseline-paper"), config.planner_config("baseline")
    assert paper.precheck is False and base.precheck is True
    assert paper.budget == base.budget == config.planner.budget and paper.k == 10


def test_slower_problems_are_told_apart_by_failed_plans():
    from services.evaluation.diagnosis import diagnose

    def row(planner, total, refined):
        return {**_row(0, planner, total, refined - 1), "plans_refined": refined}

    by_seed = {
        1: {"baseline": row("baseline", 2.0, 1), "pigi": row("pigi", 5.0, 3)},  # the order
        2: {"baseline": row("baseline", 2.0, 2), "pigi": row("pigi", 4.0, 1)},  # a longer plan
        3: {"baseline": row("baseline", 9.0, 4), "pigi": row("pigi", 1.0, 1)},  # faster
    }
    pigi = diagnose(by_seed, [1, 2, 3], ["baseline", "pigi"])["pigi"]
    assert pigi["slower_by_order"] == [1] and pigi["slower_otherwise"] == [2]
