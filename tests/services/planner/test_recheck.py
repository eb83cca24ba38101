"""`pigi recheck`: which plans a pass refines again, how their labels change, resuming, and
the paper labels' noise measured on the labelling pass alone."""

import json
import subprocess
import sys

import pytest

from services.planner.dataset import store
from services.planner.dataset.recheck import (
    JOURNAL,
    PlanCheck,
    ProblemCheck,
    RecheckConfig,
    Selection,
    apply,
    chosen,
    read_journal,
    recheck,
    unattempted,
    unspent,
)
from services.planner.dataset.summary import summarise
from services.planner.scoring import BaselineScorer
from shared.schemas.dataset import LabelledPlan, LabelSource, ProblemRecord, Recheck
from shared.schemas.outcome import AttemptStatus
from tests.builders import one_fridge_problem, solved_record

PULL = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"
REACH = "pick(tomato1) place(tomato1, fridge1::space1)"


def _plan(text, label, source, outcome=None, paper=None):
    return LabelledPlan(plan=text, label=label, source=source, outcome=outcome, paper_label=paper)


def _record(plans, problem=None, solution=None) -> ProblemRecord:
    return solved_record("table-to-fridge", 0, plans, problem=problem, solution=solution)


def test_a_pass_takes_the_scorers_first_plans_that_a_recheck_can_change():
    record = _record(
        [
            _plan("pick(a1) place(a1, s1)", 1, LabelSource.SOLUTION),  # positive: nothing to prove
            _plan(
                "pick(c1) place(c1, s1)", 0, LabelSource.REFINED, AttemptStatus.PRECHECK
            ),  # deterministic
            _plan("pull(d1) pick(e1) place(e1, s1)", 0, LabelSource.IRRELEVANT),
            _plan("pick(h1) place(h1, s1)", None, LabelSource.UNATTEMPTED),
            _plan("pick(j1) place(j1, s1)", 0, LabelSource.REFINED, AttemptStatus.TIMEOUT),
        ]
    )
    scores = [0.9, 0.9, 0.8, 0.8, 0.1]
    # order: a, c (ties: shorter first), h (shorter than e at the same score), e, j
    assert chosen(record, scores, top=3) == ["pick(h1) place(h1, s1)"]
    assert chosen(record, scores, top=4) == [
        "pick(h1) place(h1, s1)",
        "pull(d1) pick(e1) place(e1, s1)",
    ]
    assert chosen(record, scores, top=5) == [
        "pick(h1) place(h1, s1)",
        "pull(d1) pick(e1) place(e1, s1)",
        "pick(j1) place(j1, s1)",
    ]


def _check(plan, outcome, seconds=1.0):
    return PlanCheck(plan=plan, outcome=outcome, seconds=seconds)


def test_a_success_makes_a_plan_positive_and_a_failure_labels_only_unrefined_plans():
    record = _record(
        [
            _plan("a()", 0, LabelSource.IRRELEVANT, paper=0),
            _plan("b()", None, LabelSource.UNATTEMPTED),
            _plan("c()", 0, LabelSource.REFINED, AttemptStatus.TIMEOUT, paper=0),
            _plan("d()", 0, LabelSource.REFINED, AttemptStatus.FAILURE, paper=0),
            _plan("z()", 1, LabelSource.SOLUTION, AttemptStatus.SUCCESS, paper=1),
        ],
        solution="z()",
    )
    entry = ProblemCheck(
        name="p",
        problem_set="table-to-fridge",
        seed=0,
        checks=[
            _check("a()", AttemptStatus.SUCCESS, 2.0),
            _check("b()", AttemptStatus.FAILURE),
            _check("c()", AttemptStatus.SUCCESS),
            _check("d()", AttemptStatus.FAILURE),
        ],
    )
    [after] = apply([record], [entry])
    a, b, c, d, _ = after.plans
    assert (a.label, a.source, a.outcome, a.refinement_seconds) == (
        1,
        LabelSource.REFINED,
        AttemptStatus.SUCCESS,
        2.0,
    )
    assert (b.label, b.source, b.outcome) == (0, LabelSource.REFINED, AttemptStatus.FAILURE)
    assert (c.label, c.outcome) == (1, AttemptStatus.SUCCESS)
    assert (d.label, d.source, d.outcome) == (0, LabelSource.REFINED, AttemptStatus.FAILURE)
    # what each plan was before the pass is kept beside it
    assert [(p.rechecks[0].label_before, p.rechecks[0].source_before) for p in after.plans[:4]] == [
        (0, LabelSource.IRRELEVANT),
        (None, LabelSource.UNATTEMPTED),
        (0, LabelSource.REFINED),
        (0, LabelSource.REFINED),
    ]
    assert record.plans[0].label == 0  # the input records are not changed
    # applying the same journal again changes nothing
    assert apply([after], [entry]) == [after]
    # The labelling pass's noise is measured as it was: c (a refined paper negative) had
    # not refined then; a (never refined by the labelling pass) does not count at all.
    summary = summarise([after])
    assert summary["paper_negatives_refined_on_their_own"] == 2
    assert summary["paper_negatives_that_refined"] == 0
    assert summary["rechecks"]["p"]["rechecked"] == 4
    assert summary["rechecks"]["p"]["turned_positive"] == 2
    assert summary["rechecks"]["p"]["by_source_before"]["irrelevant-object"] == {
        "rechecked": 1,
        "turned_positive": 1,
    }


def test_a_pass_refines_with_the_real_refiner_relabels_and_resumes(tmp_path):
    """A shut door: the paper's procedure called both plans negative; the pass refines
    the two the scorer puts first (shortest first), the plan that opens the door refines,
    the one that reaches through the door is refused. A rerun does nothing more."""
    problem = one_fridge_problem(door_angle=0.0)
    record = _record(
        [
            _plan(REACH, 0, LabelSource.IRRELEVANT, paper=0),
            _plan(PULL, 0, LabelSource.IRRELEVANT, paper=0),
        ],
        problem=problem,
    )
    store.append(tmp_path, record)
    config = RecheckConfig(name="baseline top 2", top=2, workers=0)
    counts = recheck(config, tmp_path, BaselineScorer(), progress=False)
    [after] = list(store.read(tmp_path))
    reach, pull = after.plans
    assert (reach.label, reach.source, reach.outcome) == (
        0,
        LabelSource.REFINED,
        AttemptStatus.PRECHECK,
    )
    assert (pull.label, pull.source, pull.outcome) == (
        1,
        LabelSource.REFINED,
        AttemptStatus.SUCCESS,
    )
    assert counts["rechecked"] == 2 and counts["turned_positive"] == 1
    assert json.loads((tmp_path / "summary.json").read_text())["rechecks"]["baseline top 2"]
    journal = (tmp_path / JOURNAL).read_text()
    recheck(config, tmp_path, BaselineScorer(), progress=False)
    assert (tmp_path / JOURNAL).read_text() == journal
    assert list(store.read(tmp_path)) == [after]
    assert [len(e.checks) for e in read_journal(tmp_path)] == [2]


def _negative_rechecked(text: str, outcome: AttemptStatus, recheck: AttemptStatus):
    """A refined negative whose refinement ended `outcome`, rechecked once to `recheck`."""
    plan = _plan(text, 0, LabelSource.REFINED, outcome)
    again = Recheck(name="earlier pass", outcome=recheck, seconds=0.1, label_before=0,
                    source_before=LabelSource.REFINED)  # fmt: skip
    plan.rechecks.append(again)
    return plan


def test_an_unspent_pass_takes_the_negatives_that_gave_up_with_draws_left():
    failed_once = _negative_rechecked(
        "pick(b1) place(b1, s1)", AttemptStatus.TIMEOUT, AttemptStatus.FAILURE
    )
    spent_since = _negative_rechecked(
        "pick(g1) place(g1, s1)", AttemptStatus.FAILURE, AttemptStatus.TIMEOUT
    )
    record = _record(
        [
            _plan("pick(a1) place(a1, s1)", 0, LabelSource.REFINED, AttemptStatus.FAILURE),
            failed_once,  # its recheck gave up early
            spent_since,  # an earlier unspent pass spent its budget: not again
            _plan("pick(c1) place(c1, s1)", 0, LabelSource.REFINED, AttemptStatus.TIMEOUT),
            _plan("pick(d1) place(d1, s1)", 0, LabelSource.REFINED, AttemptStatus.PRECHECK),
            _plan("pick(e1) place(e1, s1)", 1, LabelSource.SOLUTION, AttemptStatus.SUCCESS),
            _plan("pick(f1) place(f1, s1)", 0, LabelSource.IRRELEVANT),
        ]
    )
    assert unspent(record) == ["pick(a1) place(a1, s1)", "pick(b1) place(b1, s1)"]


def test_an_unspent_pass_needs_no_scorer_and_a_model_pass_does(tmp_path):
    """The door is open wide enough to reach through: the plan that gave up refines now."""
    record = _record(
        [_plan(REACH, 0, LabelSource.REFINED, AttemptStatus.FAILURE)],
        problem=one_fridge_problem(door_angle=2.0),
    )
    store.append(tmp_path, record)
    config = RecheckConfig(name="unspent", select=Selection.UNSPENT, workers=0)
    counts = recheck(config, tmp_path, None)
    [after] = list(store.read(tmp_path))
    assert after.plans[0].label == 1 and counts["turned_positive"] == 1
    with pytest.raises(ValueError, match="scorer"):
        recheck(RecheckConfig(name="top"), tmp_path, None, progress=False)


def test_an_unattempted_pass_labels_the_plans_never_refined(tmp_path):
    """Only plans the labelling left unrefined, and no pass since; each takes its outcome
    (a plan through the wide-open door refines, one through a space it cannot reach
    fails), and a rerun of the pass has nothing left to do."""
    through = _plan(REACH, None, LabelSource.UNATTEMPTED)
    record = _record(
        [
            through,
            _plan("pick(a1) place(a1, s1)", 0, LabelSource.REFINED, AttemptStatus.TIMEOUT),
            _plan("pick(e1) place(e1, s1)", 1, LabelSource.SOLUTION, AttemptStatus.SUCCESS),
            _plan("pick(f1) place(f1, s1)", 0, LabelSource.IRRELEVANT),
        ],
        problem=one_fridge_problem(door_angle=2.0),
    )
    assert unattempted(record) == [REACH]
    store.append(tmp_path, record)
    config = RecheckConfig(name="unattempted", select=Selection.UNATTEMPTED, workers=0)
    counts = recheck(config, tmp_path, None, progress=False)
    [after] = list(store.read(tmp_path))
    assert after.plans[0].label == 1 and after.plans[0].source == LabelSource.REFINED
    assert after.plans[0].rechecks[0].source_before == LabelSource.UNATTEMPTED
    assert [p.label for p in after.plans[1:]] == [0, 1, 0]  # the others as they were
    assert counts["turned_positive"] == 1
    assert unattempted(after) == []


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ([], "--model"),
        (["--model", "models/fridges.pt", "--unspent"], "--unspent"),
        (["--unspent", "--top", "2"], "--top"),
        (["--model", "models/fridges.pt", "--unattempted"], "--unattempted"),
        (["--unattempted", "--top", "2"], "--top"),
    ],
)
def test_cli_asks_for_one_way_of_choosing_the_plans(tmp_path, extra, field):
    store.append(tmp_path, _record([_plan(REACH, 0, LabelSource.REFINED)]))
    command = [sys.executable, "-m", "services.cli.main", "recheck", "--dataset", str(tmp_path)]
    done = subprocess.run(
        [*command, *extra],
        capture_output=True,
        text=True,
    )
    assert done.returncode != 0
    assert done.stderr.strip().startswith(f"pigi recheck: error: {field}:")
    assert len(done.stderr.strip().splitlines()) == 1


def test_cli_refuses_a_directory_without_a_dataset(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.cli.main",
            "recheck",
            "--dataset",
            str(tmp_path),
            "--model",
            "models/fridges.pt",
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode != 0
    assert "--dataset" in done.stderr and len(done.stderr.strip().splitlines()) == 1
