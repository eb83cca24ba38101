"""`pigi evaluate`: rows per (problem, planner), oracle labels from the baseline's run,
resumption, the summary's arithmetic, and the files a reader looks at."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from services.evaluation.diagnosis import explain
from services.evaluation.report import markdown, summarise, write
from services.evaluation.run import EvaluateConfig, evaluate, read_rows
from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset.seeds import TEST_SEED_START
from services.planner.scoring import read_labels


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


PLANNERS = ["baseline-paper", "baseline", "pigi", "oracle"]


def _rows(times: dict[str, tuple[float, ...]], fps: int = 0) -> list[dict]:
    """One row per seed (1, 2, ...) and planner, all solved, from each planner's totals."""
    return [
        _row(seed, planner, total, fps)
        for planner, totals in times.items()
        for seed, total in enumerate(totals, start=1)
    ]


def test_summary_cuts_and_targets():
    rows = [
        _row(1, "baseline-paper", 40.0, 7),
        _row(1, "baseline", 10.0, 5),
        _row(1, "pigi", 2.0, 1),
        _row(1, "oracle", 1.0, 0),
        _row(2, "baseline-paper", 60.0, 12),
        _row(2, "baseline", 30.0, 9),
        _row(2, "pigi", 2.6, 0),
        _row(2, "oracle", 3.0, 0),
        _row(3, "baseline", 99.0, 9),  # the others missing: left out of the comparison
    ]
    s = summarise(rows, PLANNERS)
    assert s["problems"] == 2 and s["seeds"] == [1, 2]
    assert s["planners"]["baseline"]["total_seconds"]["mean"] == pytest.approx(20.0)
    c = s["cuts"]
    assert c["pigi_vs_baseline_paper_mean"] == pytest.approx(1 - 2.3 / 50.0)
    assert c["pigi_vs_baseline_paper_median"] == pytest.approx(1 - 2.3 / 50.0)
    assert c["pigi_vs_baseline_mean"] == pytest.approx(1 - 2.3 / 20.0)
    assert c["pigi_vs_baseline_median"] == pytest.approx(1 - 2.3 / 20.0)
    assert c["pigi_over_oracle_mean"] == pytest.approx(2.3 / 2.0)
    assert c["pigi_over_oracle_median"] == pytest.approx(2.3 / 2.0)
    # (B - P) / (B - O) on means
    assert c["pigi_share_of_oracle_saving_vs_baseline"] == pytest.approx((20 - 2.3) / (20 - 2))
    assert c["pigi_share_of_oracle_saving_vs_baseline_paper"] == pytest.approx(
        (50 - 2.3) / (50 - 2)
    )
    for p, median_fp in {"baseline-paper": 9.5, "baseline": 7.0, "pigi": 0.5, "oracle": 0}.items():
        assert s["planners"][p]["infeasible_refined"]["median"] == median_fp
        assert s["planners"][p]["success_rate"] == 1.0 and s["planners"][p]["solved"] == 2
        assert s["planners"][p]["validity"] == {"valid": 2, "invalid": 0, "unchecked": 0}
    assert {name: t["met"] for name, t in s["targets"].items()} == {
        "pigi_mean_within_1.2x_oracle": True,
        "pigi_cuts_mean_vs_baseline_paper_by_80_percent": True,
        "pigi_achieves_70_percent_of_oracle_saving_vs_baseline": True,
        "pigi_median_infeasible_refined_at_most_1": True,
        "every_solution_valid": True,
    }
    assert s["targets"]["pigi_mean_within_1.2x_oracle"]["at_most"] == 1.2
    assert s["targets"]["every_solution_valid"]["solutions"] == 8

    rows[2] = _row(1, "pigi", 9.0, 4, success=False)
    rows[6] = {**_row(2, "pigi", 25.0, 3), "solution_score": 0.2}  # refined late
    s = summarise(rows, PLANNERS)
    assert s["planners"]["pigi"]["success_rate"] == 0.5
    assert {name: t["met"] for name, t in s["targets"].items()} == {
        "pigi_mean_within_1.2x_oracle": False,  # 17 / 2
        "pigi_cuts_mean_vs_baseline_paper_by_80_percent": False,  # 1 - 17 / 50
        "pigi_achieves_70_percent_of_oracle_saving_vs_baseline": False,  # 3 / 18
        "pigi_median_infeasible_refined_at_most_1": False,  # 3, of the solved problem
        "every_solution_valid": True,  # the unsolved problem has no solution to check
    }
    assert s["targets"]["pigi_achieves_70_percent_of_oracle_saving_vs_baseline"][
        "value"
    ] == pytest.approx(3 / 18)
    d = s["diagnosis"]
    assert d["unsolved"] == [{"seed": 1, "planner": "pigi", "plans_refined": None,
                              "total_seconds": 9.0}]  # fmt: skip
    assert d["pigi"]["deferred_seeds"] == [2]
    assert d["pigi"]["deferred_time_share"] == pytest.approx(25.0 / 34.0)
    assert s["solved_by_all"]["problems"] == 1  # seed 1: pigi failed
    both = s["solved_by_all"]["cuts"]
    assert both["pigi_vs_baseline_mean"] == pytest.approx(1 - 25.0 / 30.0)
    assert both["pigi_vs_baseline_paper_mean"] == pytest.approx(1 - 25.0 / 60.0)
    assert both["pigi_over_oracle_mean"] == pytest.approx(25.0 / 3.0)
    assert both["pigi_share_of_oracle_saving_vs_baseline"] == pytest.approx(5.0 / 27.0)
    assert d["pigi"]["slower_than"] == {
        "baseline-paper": {"by_order": [], "otherwise": []},
        "baseline": {"by_order": [], "otherwise": []},
    }
    why = "\n".join(explain(s))
    assert "pigi on 1" in why and "On 1 problems (2)" in why and "Missed:" in why
    assert "every solution valid" not in why.split("Missed:")[1]
    assert c["oracle_vs_baseline_paper_mean"] == pytest.approx(1 - 2.0 / 50.0)
    assert "The Oracle cuts baseline-paper's mean by 96%: a better order" in why


def test_a_solution_is_set_aside_by_the_pass_that_tried_it_not_by_its_score():
    """A calibrated model scores most solutions under 0.5 and the planner still refines
    them in its first pass (a batch with at most one plan over the threshold keeps every
    plan over the floor): the row's pass decides. Rows made before it: the score."""
    from services.evaluation.diagnosis import set_aside

    low_first = {**_row(1, "pigi", 2.0, 0), "solution_score": 0.2, "solution_tried_in": "first"}
    high_aside = {**_row(2, "pigi", 2.0, 0), "solution_tried_in": "set aside"}
    assert not set_aside(low_first) and set_aside(high_aside)
    assert set_aside({**_row(3, "pigi", 2.0, 0), "solution_score": 0.2})  # an older row
    assert not set_aside(_row(4, "pigi", 2.0, 0, success=False))
    rows = _rows({p: (10.0, 10.0) for p in PLANNERS})
    rows[4], rows[5] = low_first, high_aside  # pigi's two problems
    s = summarise(rows, PLANNERS)
    assert s["planners"]["pigi"]["deferred_solutions"] == 1
    assert s["diagnosis"]["pigi"]["deferred_seeds"] == [2]


def test_a_cut_the_oracle_misses_too_is_not_blamed_on_the_order():
    """PIGI as fast as the Oracle, both cutting the paper's baseline by 70%: no order of
    the same plans reaches 80%, and the summary says so."""
    rows = _rows({"baseline-paper": (10.0, 10.0), "baseline": (5.0, 5.0),
                  "pigi": (3.0, 3.0), "oracle": (3.0, 3.0)})  # fmt: skip
    s = summarise(rows, PLANNERS)
    assert s["targets"]["pigi_cuts_mean_vs_baseline_paper_by_80_percent"]["met"] is False
    why = "\n".join(explain(s))
    assert "The Oracle itself cuts baseline-paper's mean by only 70%: no order" in why


def test_a_target_missed_by_less_than_its_rounding_shows_the_digits_that_miss():
    """PIGI cuts the paper's baseline by 79.6% and is 1.204x the Oracle: written at the
    table's precision both would read as the bound itself ("80%: MISSED")."""
    rows = _rows({"baseline-paper": (10.0, 10.0), "baseline": (4.0, 4.0),
                  "pigi": (2.04, 2.04), "oracle": (1.694, 1.694)})  # fmt: skip
    text = markdown("table-to-fridge", summarise(rows, PLANNERS), "pigi evaluate")
    assert "baseline-paper at least 80%: 79.6%: MISSED" in text
    assert "at most 1.2x the Oracle's: 1.204x: MISSED" in text
    rows = _rows({"baseline-paper": (10.0, 10.0), "baseline": (4.0, 4.0),
                  "pigi": (1.0, 1.0), "oracle": (1.0, 1.0)})  # fmt: skip
    text = markdown("table-to-fridge", summarise(rows, PLANNERS), "pigi evaluate")
    assert "baseline-paper at least 80%: 90%: met" in text  # no digits it does not need


def test_the_headline_sets_each_sets_cut_and_ratio_beside_the_papers_own():
    """The paper's published means per set (`PAPER_MEANS`): the stapler set's 191, 35 and 19
    s are an 82% cut and 1.84x its Oracle; a set the paper has no row for gets no note."""
    rows = _rows({"baseline-paper": (10.0, 10.0), "baseline": (4.0, 4.0),
                  "pigi": (2.0, 2.0), "oracle": (1.0, 1.0)})  # fmt: skip
    summary = summarise(rows, PLANNERS)
    text = markdown("fridge-to-fridge-stapler", summary, "pigi evaluate")
    assert "mean total time cut by 80%, median by 80% (paper: 82% on the means)." in text
    assert "mean 2.00x, median 2.00x the Oracle's (paper: 1.84x)." in text
    other = markdown("some-other-set", summary, "pigi evaluate")
    assert "paper:" not in other and "mean total time cut by 80%" in other


def test_a_target_comes_with_where_it_falls_on_resampled_problems():
    """PIGI is 1.5x the Oracle on every problem but one, where both take 10 s: the ratio is
    1.33x, and resampled sets that draw that problem more often come nearer 1, so the
    interval reaches under 1.2x. It comes from a seeded generator: the same on every call."""
    pigi = (1.5,) * 19 + (10.0,)
    rows = _rows({"baseline-paper": (10.0,) * 20, "baseline": (3.0,) * 19 + (10.0,),
                  "pigi": pigi, "oracle": (1.0,) * 19 + (10.0,)})  # fmt: skip
    s = summarise(rows, PLANNERS)
    ratio = s["targets"]["pigi_mean_within_1.2x_oracle"]
    low, high = ratio["interval"]
    assert ratio["value"] == pytest.approx(1.925 / 1.45)
    assert 1.1 < low < 1.2 < ratio["value"] < high <= 1.5  # 1.5: sets without that problem
    assert summarise(rows, PLANNERS)["targets"] == s["targets"]
    cut = s["targets"]["pigi_cuts_mean_vs_baseline_paper_by_80_percent"]["interval"]
    assert cut[0] < 1 - 1.925 / 10.0 < cut[1]
    assert "interval" not in s["targets"]["every_solution_valid"]
    text = markdown("table-to-fridge", s, "pigi evaluate")
    assert f"1.2x the Oracle's: {ratio['value']:.2f}x: MISSED (90% of resampled" in text
    share = s["targets"]["pigi_achieves_70_percent_of_oracle_saving_vs_baseline"]
    assert share["interval"][0] < share["value"] < share["interval"][1]
    # An Oracle slower than the baseline on one problem in three: some resampled sets have
    # it no faster, and the share, whose sign then flips, gets no interval.
    rows = _rows({"baseline-paper": (10.0,) * 3, "baseline": (2.0, 2.0, 1.0),
                  "pigi": (1.5,) * 3, "oracle": (1.0, 1.0, 2.0)})  # fmt: skip
    s = summarise(rows, PLANNERS)
    share = s["targets"]["pigi_achieves_70_percent_of_oracle_saving_vs_baseline"]
    assert share["value"] == pytest.approx((5 / 3 - 1.5) / (5 / 3 - 4 / 3))
    assert "interval" not in share
    assert "interval" in s["targets"]["pigi_mean_within_1.2x_oracle"]
    one = summarise([r for r in rows if r["seed"] == 1], PLANNERS)  # one problem: none
    assert "interval" not in one["targets"]["pigi_mean_within_1.2x_oracle"]


def test_the_summary_and_figures_show_four_planners(tmp_path):
    rows = _rows({"baseline-paper": (40.0, 60.0), "baseline": (10.0, 30.0),
                  "pigi": (2.0, 2.6), "oracle": (1.0, 3.0)})  # fmt: skip
    rows[0] = _row(1, "baseline-paper", 120.0, 0, success=False)
    summary = write("table-to-fridge", rows, PLANNERS, tmp_path, "pigi evaluate ...")
    text = (tmp_path / "summary.md").read_text()
    for p in PLANNERS:
        assert f"| {p} | " in text
    assert "| baseline-paper | 50% (1) | 1 / 0 / 0 |" in text
    assert "the paper's baseline (baseline-paper): mean total time cut by" in text
    assert "our baseline (baseline, with the opening check): mean total time cut by" in text
    assert "Share of the Oracle's possible saving that PIGI achieves" in text
    assert "## On the 1 problems every planner solved" in text
    assert "PIGI's mean cut against baseline-paper at least 80%: 97%: met" in text
    assert "every solution valid (replayed by the validator): 0 of 7 not valid: met" in text
    assert "Unsolved: baseline-paper on 1" in text
    assert "no feasible label" not in text
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["summary"]["targets"] == json.loads(json.dumps(summary["targets"]))
    assert set(results["summary"]["targets"]) == {
        "pigi_mean_within_1.2x_oracle",
        "pigi_cuts_mean_vs_baseline_paper_by_80_percent",
        "pigi_achieves_70_percent_of_oracle_saving_vs_baseline",
        "pigi_median_infeasible_refined_at_most_1",
        "every_solution_valid",
    }
    for png in ("runtime.png", "false_positives.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"


def test_one_colour_per_planner():
    from services.evaluation.report import COLOURS

    assert set(COLOURS) == set(PLANNERS) and len(set(COLOURS.values())) == len(PLANNERS)


@pytest.mark.parametrize(
    ("planners", "cuts", "targets"),
    [
        (
            ["baseline", "pigi"],
            {"pigi_vs_baseline_mean", "pigi_vs_baseline_median"},
            {"pigi_median_infeasible_refined_at_most_1", "every_solution_valid"},
        ),
        (
            ["pigi", "oracle"],
            {"pigi_over_oracle_mean", "pigi_over_oracle_median"},
            {
                "pigi_mean_within_1.2x_oracle",
                "pigi_median_infeasible_refined_at_most_1",
                "every_solution_valid",
            },
        ),
        (
            ["baseline-paper", "pigi", "oracle"],
            {
                "pigi_vs_baseline_paper_mean",
                "pigi_vs_baseline_paper_median",
                "pigi_share_of_oracle_saving_vs_baseline_paper",
                "oracle_vs_baseline_paper_mean",
                "pigi_over_oracle_mean",
                "pigi_over_oracle_median",
            },
            {
                "pigi_mean_within_1.2x_oracle",
                "pigi_cuts_mean_vs_baseline_paper_by_80_percent",
                "pigi_median_infeasible_refined_at_most_1",
                "every_solution_valid",
            },
        ),
        (["baseline", "oracle"], set(), {"every_solution_valid"}),
    ],
)
def test_metrics_that_need_absent_planners_are_absent(tmp_path, planners, cuts, targets):
    rows = _rows({"baseline-paper": (40.0, 60.0), "baseline": (10.0, 30.0),
                  "pigi": (2.0, 2.6), "oracle": (1.0, 3.0)})  # fmt: skip
    summary = write("table-to-fridge", rows, planners, tmp_path, "pigi evaluate ...")
    assert set(summary["planners"]) == set(planners)
    assert set(summary["cuts"]) == cuts
    assert set(summary["targets"]) == targets
    assert set(summary["solved_by_all"]["cuts"]) == cuts
    text = (tmp_path / "summary.md").read_text()
    for absent in set(PLANNERS) - set(planners):
        assert f"| {absent} |" not in text
    assert ("Oracle's possible saving" in text) == any("share" in k for k in cuts)
    assert ("## Headline" in text) == ("pigi" in planners)
    assert (tmp_path / "runtime.png").exists() and (tmp_path / "false_positives.png").exists()


def test_no_oracle_saving_to_share_is_null_not_a_crash(tmp_path):
    # B == O: the Oracle saves nothing against either baseline
    rows = _rows({"baseline-paper": (5.0, 7.0), "baseline": (5.0, 7.0),
                  "pigi": (6.0, 6.0), "oracle": (5.0, 7.0)})  # fmt: skip
    summary = write("table-to-fridge", rows, PLANNERS, tmp_path, "pigi evaluate ...")
    assert summary["cuts"]["pigi_share_of_oracle_saving_vs_baseline"] is None
    assert summary["cuts"]["pigi_share_of_oracle_saving_vs_baseline_paper"] is None
    target = summary["targets"]["pigi_achieves_70_percent_of_oracle_saving_vs_baseline"]
    assert target == {"met": None, "value": None, "at_least": 0.7}
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["summary"]["cuts"]["pigi_share_of_oracle_saving_vs_baseline"] is None
    text = (tmp_path / "summary.md").read_text()
    assert "against baseline: -: not judged" in text
    assert "70 percent" not in text.split("Missed:")[1]  # not judged is not missed


def test_zero_problems_report_without_metrics(tmp_path):
    rows = [_row(1, "baseline", 3.0, 0)]  # no problem has every planner
    summary = write("table-to-fridge", rows, PLANNERS, tmp_path, "pigi evaluate ...")
    assert summary["problems"] == 0
    assert all(v is None for v in summary["cuts"].values())
    assert summary["targets"]["every_solution_valid"]["met"] is None  # nothing to check
    assert "not judged" in (tmp_path / "summary.md").read_text()
    assert not (tmp_path / "runtime.png").exists()


def test_a_planner_that_solves_nothing_is_not_judged_on_its_solutions(tmp_path):
    rows = [
        _row(seed, p, 120.0 if p == "pigi" else 5.0, 0, success=p != "pigi")
        for seed in (1, 2)
        for p in PLANNERS
    ]
    summary = write("table-to-fridge", rows, PLANNERS, tmp_path, "pigi evaluate ...")
    assert summary["planners"]["pigi"]["success_rate"] == 0.0
    assert summary["targets"]["pigi_median_infeasible_refined_at_most_1"]["met"] is None
    assert summary["targets"]["pigi_mean_within_1.2x_oracle"]["met"] is False
    assert summary["solved_by_all"]["problems"] == 0
    assert (tmp_path / "false_positives.png").read_bytes()[:4] == b"\x89PNG"


def test_every_solution_must_carry_a_valid_verdict(tmp_path):
    rows = _rows({"baseline-paper": (4.0, 6.0), "baseline": (3.0, 5.0),
                  "pigi": (1.0, 1.0), "oracle": (1.0, 1.0)})  # fmt: skip
    refused = "segment 18 (arm of action 3), waypoint 99: collision: fridge2::door3 with can1"
    rows[2] = {**rows[2], "valid": refused}  # baseline, seed 1
    rows[5] = {k: v for k, v in rows[5].items() if k != "valid"}  # pigi, seed 2: never replayed
    rows[7] = {**rows[7], "valid": None}  # oracle, seed 2: solved, but no verdict
    summary = write("table-to-fridge", rows, PLANNERS, tmp_path, "pigi evaluate ...")
    p = summary["planners"]
    assert p["baseline-paper"]["validity"] == {"valid": 2, "invalid": 0, "unchecked": 0}
    assert p["baseline"]["validity"] == {"valid": 1, "invalid": 1, "unchecked": 0}
    assert p["pigi"]["validity"] == {"valid": 1, "invalid": 0, "unchecked": 1}
    assert p["oracle"]["validity"] == {"valid": 1, "invalid": 0, "unchecked": 1}
    assert summary["targets"]["every_solution_valid"] == {
        "met": False, "value": 3, "at_most": 0, "solutions": 8}  # fmt: skip
    assert summary["diagnosis"]["not_valid"] == [
        {"seed": 1, "planner": "baseline", "violation": refused},
        {"seed": 2, "planner": "pigi", "violation": None},
        {"seed": 2, "planner": "oracle", "violation": None},
    ]
    text = (tmp_path / "summary.md").read_text()
    assert "| baseline | 100% (2) | 1 / 1 / 0 |" in text
    assert "3 of 8 not valid: MISSED" in text
    assert f"baseline on 1 ({refused})" in text and "pigi on 2 (no verdict in the row)" in text


@pytest.mark.slow  # it plans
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
    with pytest.raises(SystemExit) as done:  # argparse's own exit, status 2
        main(["evaluate", "--problem-set", "table-to-fridge", "--threshold", "1.5", "--out", "x"])
    assert (
        done.value.code == 2
        and "--threshold: 1.5 is not between 0 and 1" in capsys.readouterr().err
    )


def test_the_reproduce_command_carries_a_threshold_and_first_draws_that_were_set():
    import argparse

    from services.evaluation.cli import _command

    args = argparse.Namespace(problem_set="fridge-to-fridge", n=5, planners="pigi", out="o",
                              model="m.pt", via="process", workers=1, max_seconds=None,
                              threshold=None, first_draws=None, early_retries=True,
                              refine_seed=0, oracle_labels=None)  # fmt: skip
    assert "--threshold" not in _command(args) and "--first-draws" not in _command(args)
    assert "early-retries" not in _command(args)
    args.threshold = 0.0
    assert _command(args).endswith("--threshold 0.0")
    args.first_draws = 10
    assert _command(args).endswith("--threshold 0.0 --first-draws 10")
    args.early_retries = False
    assert _command(args).endswith("--first-draws 10 --no-early-retries")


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


def test_slower_problems_are_told_apart_by_failed_plans_per_baseline():
    from services.evaluation.diagnosis import diagnose

    def row(planner, total, refined):
        return {**_row(0, planner, total, refined - 1), "plans_refined": refined}

    by_seed = {
        1: {"baseline-paper": row("baseline-paper", 9.0, 6), "baseline": row("baseline", 2.0, 1),
            "pigi": row("pigi", 5.0, 3)},  # the order, against baseline only
        2: {"baseline-paper": row("baseline-paper", 3.0, 2), "baseline": row("baseline", 2.0, 2),
            "pigi": row("pigi", 4.0, 1)},  # a longer plan, against both
        3: {"baseline-paper": row("baseline-paper", 0.5, 1), "baseline": row("baseline", 9.0, 4),
            "pigi": row("pigi", 1.0, 1)},  # faster than baseline, slower than baseline-paper
    }  # fmt: skip
    pigi = diagnose(by_seed, [1, 2, 3], ["baseline-paper", "baseline", "pigi"])["pigi"]
    assert pigi["slower_than"] == {
        "baseline-paper": {"by_order": [], "otherwise": [2, 3]},
        "baseline": {"by_order": [1], "otherwise": [2]},
    }
    only_ours = diagnose(by_seed, [1, 2, 3], ["baseline", "pigi"])["pigi"]
    assert set(only_ours["slower_than"]) == {"baseline"}


def test_pigis_seconds_over_the_oracles_are_split_by_where_they_go():
    from services.evaluation.diagnosis import over_oracle

    def row(planner, total, wasted):
        return {**_row(0, planner, total, 0), "wasted_seconds": wasted}

    by_seed = {
        1: {"pigi": row("pigi", 3.0, 1.5), "oracle": row("oracle", 1.0, 0.0)},
        2: {"pigi": row("pigi", 1.0, 0.0), "oracle": row("oracle", 1.2, 0.5)},
    }
    gap = over_oracle(by_seed, [1, 2])
    # per problem: PIGI 2.0 s, the Oracle 1.1 s; failing plans 0.75 against 0.25, the
    # solution 0.95 against 0.55; the rest (_row's total less its parts) 0.0 against 0.1
    assert gap["mean_seconds"] == pytest.approx(0.9)
    assert gap["parts"] == pytest.approx(
        {"failing_plans": 0.5, "solution_refinement": 0.4, "task_planning": 0.0,
         "scoring": 0.1, "rest": -0.1}
    )  # fmt: skip
    assert gap["largest_seed"] == 1 and gap["largest_mean_seconds"] == pytest.approx(1.0)
    assert gap["ratio_with_oracles_failing_plans"] == pytest.approx(1.5 / 1.1)
    rows = [{**r, "seed": seed} for seed, rs in by_seed.items() for r in rs.values()]
    why = "\n".join(explain(summarise(rows, ["pigi", "oracle"])))
    assert "+0.90 s per problem against the Oracle's: refining plans that failed +0.50 s" in why
    assert "1.36x the Oracle's" in why


def test_the_default_is_four_planners_with_the_baseline_first(capsys):
    from services.cli.main import main
    from services.evaluation.run import PLANNERS as DEFAULT

    assert list(DEFAULT) == PLANNERS
    config = EvaluateConfig(problem_set="table-to-fridge", n=50, out=Path("unused"))
    assert config.planners == DEFAULT
    # the Baseline's run labels the problem for the Oracle, so it goes first
    assert config.order() == ["baseline", "baseline-paper", "pigi", "oracle"]
    assert config.seeds()[::49] == [TEST_SEED_START, TEST_SEED_START + 49]
    assert config.planner.max_seconds == 120.0
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    assert "default: baseline-paper,baseline,pigi,oracle" in " ".join(
        capsys.readouterr().out.split()
    )


def test_infeasible_plans_that_reached_sampling_are_reported_beside_all_of_them():
    rows = [
        {**_row(1, "baseline", 10.0, 5), "infeasible_sampled": 1},
        {**_row(2, "baseline", 10.0, 3), "infeasible_sampled": 3},
        _row(1, "pigi", 2.0, 2),  # an older row without the field
        {**_row(2, "pigi", 2.0, 2), "infeasible_sampled": 0},
    ]
    summary = summarise(rows, ["baseline", "pigi"])
    base, pigi = summary["planners"]["baseline"], summary["planners"]["pigi"]
    assert base["infeasible_refined"]["median"] == 4
    assert base["infeasible_sampled"]["median"] == 2
    assert pigi["infeasible_sampled"]["median"] == 0
    assert "of them sampled" in markdown("table-to-fridge", summary, "pigi evaluate")


def test_an_oracle_miss_where_the_baseline_missed_too_is_told_as_no_label():
    rows = _rows({"baseline-paper": (40.0, 60.0), "baseline": (10.0, 30.0),
                  "pigi": (2.0, 2.6), "oracle": (1.0, 3.0)})  # fmt: skip
    # _rows is planner by planner: [paper 1, paper 2, baseline 1, baseline 2, ...]
    rows[2] = _row(1, "baseline", 120.0, 300, success=False)
    rows[6] = _row(1, "oracle", 120.0, 300, success=False)
    why = "\n".join(explain(summarise(rows, PLANNERS)))
    assert "The Oracle had no feasible label on 1:" in why
    rows[2] = _row(1, "baseline", 10.0, 3)  # the Baseline solved it: a refinement miss
    assert "no feasible label" not in "\n".join(explain(summarise(rows, PLANNERS)))


def test_given_oracle_labels_need_no_baseline_run_and_must_cover_the_problems(tmp_path, capsys):
    from services.cli.main import main

    key = f"table-to-fridge:{TEST_SEED_START}"
    given = {key: {"pick(a) place(a, b)": 1.0}}
    config = EvaluateConfig(problem_set="table-to-fridge", n=1, out=tmp_path,
                            planners=("pigi", "oracle"), oracle_labels=given)  # fmt: skip
    assert config.order() == ["pigi", "oracle"]  # nobody labels: the labels are given
    assert replace(config, oracle_labels=None).order() == ["baseline", "pigi", "oracle"]

    labels = tmp_path / "oracle_labels.json"
    labels.write_text(json.dumps({"labels": given}))
    base = ["evaluate", "--problem-set", "table-to-fridge", "--out", str(tmp_path / "o")]
    assert main([*base, "--planners", "baseline", "--oracle-labels", str(labels)]) == 2
    assert "--oracle-labels" in capsys.readouterr().err and not (tmp_path / "o").exists()
    assert main([*base, "--n", "2", "--planners", "oracle", "--oracle-labels", str(labels)]) == 2
    err = capsys.readouterr().err
    assert f"no labels for table-to-fridge:{TEST_SEED_START + 1}" in err
    for bad in ("not json", '{"labels": []}', '{"labels": null}', "[1]",
                json.dumps({"labels": {key: {"pick(a) place(a, b)": "x"}}})):  # fmt: skip
        (tmp_path / "bad.json").write_text(bad)
        assert (
            main([*base, "--planners", "oracle", "--oracle-labels", str(tmp_path / "bad.json")])
            == 2
        )
        assert "--oracle-labels" in capsys.readouterr().err
    # Rows drawn otherwise are not this run's to resume.
    out = tmp_path / "o"
    out.mkdir()
    (out / "results.jsonl").write_text(json.dumps({**_row(TEST_SEED_START, "oracle", 1.0, 0),
                                                   "refine_seed": 0}) + "\n")  # fmt: skip
    resume = [*base, "--n", "1", "--planners", "oracle", "--oracle-labels", str(labels)]
    assert main([*resume, "--refine-seed", "1"]) == 2
    err = capsys.readouterr().err
    assert "error: --out:" in err and "refine seed 0" in err and "its own run's labels" in err
    # and so are rows whose plans spent their draws otherwise
    (out / "results.jsonl").write_text(json.dumps({**_row(TEST_SEED_START, "oracle", 1.0, 0),
                                                   "refine_seed": 1, "labels_given": True,
                                                   "early_retries": False}) + "\n")  # fmt: skip
    assert main([*resume, "--refine-seed", "1"]) == 2
    assert "--no-early-retries" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*base, "--refine-seed", "-1"])
    assert "--refine-seed" in capsys.readouterr().err


def test_a_resumed_run_names_the_code_its_kept_rows_were_made_by(tmp_path):
    from services.evaluation.cli import _other_code

    config = EvaluateConfig(
        problem_set="table-to-fridge", n=2, out=tmp_path, planners=("baseline",)
    )
    assert _other_code(config, "new") == ""  # nothing to resume
    rows = [{**_row(TEST_SEED_START, "baseline", 1.0, 0), "code": "old"},
            {**_row(TEST_SEED_START + 1, "baseline", 1.0, 0), "code": "new"},
            {**_row(TEST_SEED_START, "baseline", 1.0, 0), "code": "other",
             "problem_set": "fridge-to-fridge"}]  # fmt: skip
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert _other_code(config, "new") == "old"  # another set's rows are not this run's
    assert _other_code(config, "old") == "new"


def test_the_reproduce_command_carries_the_refine_seed_and_given_labels():
    import argparse

    from services.evaluation.cli import _command

    args = argparse.Namespace(problem_set="fridge-to-fridge", n=5, planners="pigi,oracle",
                              out="o", model="m.pt", via="process", workers=1,
                              max_seconds=None, threshold=None, first_draws=None,
                              early_retries=True, refine_seed=0,
                              oracle_labels=None)  # fmt: skip
    assert "--refine-seed" not in _command(args) and "--oracle-labels" not in _command(args)
    args.refine_seed, args.oracle_labels = 1, "docs/results/fridge-to-fridge/oracle_labels.json"
    assert _command(args).endswith(
        "--refine-seed 1 --oracle-labels docs/results/fridge-to-fridge/oracle_labels.json"
    )


@pytest.mark.slow  # it plans
def test_an_oracle_on_given_labels_refines_with_this_runs_draws(tmp_path):
    first = EvaluateConfig(
        problem_set="table-to-fridge",
        n=1,
        out=tmp_path / "first",
        planners=("oracle",),
        planner=PlannerConfig.from_options(k=10, plan_attempts=20, max_seconds=60.0),
    )
    evaluate(first, progress=False)
    labels = read_labels(tmp_path / "first" / "oracle_labels.json")
    again = replace(
        first,
        out=tmp_path / "again",
        oracle_labels=labels,
        planner=replace(first.planner, seed=1),
    )
    rows = evaluate(again, progress=False)
    assert [(r["planner"], r["refine_seed"], r["labels_given"]) for r in rows] == [
        ("oracle", 1, True)
    ]
    assert read_labels(tmp_path / "again" / "oracle_labels.json") == labels  # recorded
    known = labels[f"table-to-fridge:{TEST_SEED_START}"]
    assert rows[0]["success"]  # scored by the given labels: its plan's score is its label
    assert rows[0]["solution_score"] == known.get(rows[0]["plan"], 0.0)


def test_a_summary_says_where_the_draws_and_the_oracles_labels_came_from():
    rows = _rows({"baseline": (3.0, 2.0), "pigi": (2.0, 1.0), "oracle": (1.5, 1.0)})
    planners = ["baseline", "pigi", "oracle"]

    def text(**fields):
        summary = summarise([{**r, **fields} for r in rows], planners)
        return summary, markdown("table-to-fridge", summary, "pigi ...")

    plain, words = text()  # rows from before the fields: seed 0, their own run's labels
    assert plain["refine_seeds"] == [0] and plain["labels_given"] is False
    assert "Refinement draws" not in words and "--oracle-labels" not in words
    redrawn, words = text(refine_seed=1)
    assert redrawn["refine_seeds"] == [1]
    assert "Refinement draws from seed 1." in words and "--oracle-labels" not in words
    _, words = text(refine_seed=1, labels_given=True)
    assert "Refinement draws from seed 1. The Oracle refines by another run's labels" in words
    assert "not how these draws fall" in words
    _, words = text(labels_given=True)
    assert "Refinement draws" not in words and "another run's labels (`--oracle-labels`)." in words


def test_pigi_rows_scored_by_another_model_are_not_resumed(tmp_path, capsys):
    """A rerun into the same --out with another checkpoint would mix two models' rows in one
    table: each PIGI row records its model's digest, and another model's rows are refused."""
    from services.cli.main import main
    from services.evaluation.run import mismatch

    old, new = tmp_path / "old.pt", tmp_path / "new.pt"
    old.write_bytes(b"one checkpoint")
    new.write_bytes(b"another checkpoint")
    out = tmp_path / "o"
    config = EvaluateConfig(problem_set="table-to-fridge", n=1, out=out, planners=("pigi",),
                            model=str(old))  # fmt: skip
    out.mkdir()
    drawn = {**_row(TEST_SEED_START, "pigi", 1.0, 0), **config.draws()}  # this run's draws
    row = {**drawn, "model": config.model_digest()}
    (out / "results.jsonl").write_text(json.dumps(row) + "\n")
    assert mismatch(config) is None  # the same model: its rows resume
    assert mismatch(replace(config, planners=("baseline",))) is None  # no PIGI this time
    assert mismatch(replace(config, via="http")) is None  # the service's model is its own
    base = ["evaluate", "--problem-set", "table-to-fridge", "--n", "1", "--planners", "pigi",
            "--out", str(out)]  # fmt: skip
    assert main([*base, "--model", str(new)]) == 2
    err = capsys.readouterr().err
    assert "error: --out:" in err and "new.pt" in err and config.model_digest() in err
    # rows from before rows recorded their model are not taken for this one's either
    (out / "results.jsonl").write_text(json.dumps(drawn) + "\n")
    assert main([*base, "--model", str(old)]) == 2
    assert "did not record" in capsys.readouterr().err
