"""`PlannerConfig.from_options` (the one factory from user options to a planner config),
and the planner's statistics."""

from __future__ import annotations

from dataclasses import replace

import pytest

from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.failed_steps import FailedSteps
from services.planner.problems import generate_problem
from services.planner.scoring import BaselineScorer
from shared.domain.symbolic import ground
from shared.schemas import TaskPlan
from shared.schemas.jobs import PlanOptions
from shared.schemas.outcome import AttemptPass, AttemptStatus, PlannerName
from shared.schemas.solution import PlanAttempt


@pytest.mark.parametrize("planner", list(PlannerName))
def test_precheck_is_off_only_for_the_papers_baseline(planner):
    config = PlannerConfig.from_options(planner=planner)
    assert config.precheck is (planner != PlannerName.BASELINE_PAPER)
    assert PlannerConfig.from_options(planner=planner.value).precheck is config.precheck


def test_an_explicit_precheck_overrides_the_planners_default():
    assert PlannerConfig.from_options(planner="baseline-paper", precheck=True).precheck
    assert not PlannerConfig.from_options(planner="baseline", precheck=False).precheck


def test_unset_budgets_take_the_refiners_defaults():
    default, config = PlannerConfig(), PlannerConfig.from_options(plan_attempts=7)
    assert config.budget.attempts == 7 and config.budget.seconds == default.budget.seconds
    assert PlannerConfig.from_options() == default


def test_job_options_default_to_the_refiner_budget():
    """A job with no options plans as `pigi plan` does: with the refiner's budget."""
    options, budget = PlanOptions(), PlannerConfig.from_options().budget
    assert (options.plan_seconds, options.plan_attempts) == (budget.seconds, budget.attempts)


def test_an_unknown_planner_is_refused():
    with pytest.raises(ValueError, match="nope"):
        PlannerConfig.from_options(planner="nope")


def test_plans_the_opening_check_refuses_are_counted_apart():
    """Of the infeasible plans before the solution, those refused before sampling."""
    problem = generate_problem("fridge-to-fridge", 3)
    stats = plan(problem, BaselineScorer(), PlannerConfig.from_options(max_seconds=60.0)).statistics
    assert stats.success
    refused = [a for a in stats.attempts if a.status == AttemptStatus.PRECHECK]
    assert refused, "this problem's shortest plans leave the goal's fridge shut"
    assert stats.prechecked == len(refused) <= stats.infeasible_refined


@pytest.mark.parametrize("planner", list(PlannerName))
def test_demotion_is_off_only_for_the_papers_baseline(planner):
    assert PlannerConfig.from_options(planner=planner).demote is planner.demotes
    assert planner.demotes is (planner != PlannerName.BASELINE_PAPER)
    assert not PlannerConfig.from_options(planner="baseline", demote=False).demote


def test_job_options_carry_demotion():
    from services.planner.jobs import planner_config
    from shared.schemas.jobs import JobRequest

    request = JobRequest(problem_set="table-to-fridge", seed=0, options=PlanOptions(demote=False))
    assert not planner_config(request, {}).demote
    assert planner_config(JobRequest(problem_set="table-to-fridge", seed=0), {}).demote


def test_a_failed_step_sets_the_plans_that_take_it_aside():
    """Refinement proper: no plan refined in the first pass takes a step (an action from a
    symbolic state) an earlier plan failed at; with demotion off, the same problem refines
    such plans."""

    def first_pass(demote: bool):
        config = PlannerConfig.from_options(max_seconds=60.0, demote=demote)
        stats = plan(problem, BaselineScorer(), config).statistics
        assert stats.success
        return stats

    def extends_earlier_failure(attempts) -> int:
        failed = FailedSteps(ground(problem))
        count = 0
        for a in attempts:
            task_plan = TaskPlan.parse(a.plan)
            count += failed.covers(task_plan)
            failed.record(task_plan, a.status, a.failed_action, a.colliding)
        return count

    problem = generate_problem("fridge-to-fridge", 5)
    plain, demoting = first_pass(False), first_pass(True)
    assert plain.demoted == 0 and extends_earlier_failure(plain.attempts) > 0
    assert demoting.demoted > 0 and extends_earlier_failure(demoting.attempts) == 0
    assert demoting.infeasible_refined <= plain.infeasible_refined


def test_job_options_and_the_cli_carry_first_draws():
    from services.cli.main import _plan_config, build_parser
    from services.planner.jobs import planner_config
    from shared.schemas.jobs import JobRequest

    options = PlanOptions(first_draws=10)
    request = JobRequest(problem_set="table-to-fridge", seed=0, options=options)
    assert planner_config(request, {}).first_draws == 10
    args = build_parser().parse_args(["plan", "--problem-set", "table-to-fridge", "--seed", "0",
                                      "--first-draws", "10"])  # fmt: skip
    assert _plan_config(args).first_draws == 10


class _Ranked:
    """Scores plans by a fixed table (others 0.6): a model's order, not ties."""

    name = "ranked"

    def __init__(self, table: dict[str, float]) -> None:
        self.table = table

    def score(self, problem, plans):
        return [self.table.get(p.skeleton, 0.6) for p in plans]


def test_a_better_scored_plan_stopped_after_its_first_draws_goes_on_before_worse_ones():
    """With a model's scores, the top plan whose search stopped after its first draws goes
    on before any lower-scored plan has its first try; read as odds, while its odds after
    those draws still beat the next plan's score."""
    from tests.builders import one_fridge_problem

    problem = one_fridge_problem(door_angle=0.0)
    best = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"
    config = PlannerConfig.from_options(max_seconds=60.0, first_draws=2)
    for scorer in (_Ranked({best: 0.9}), _Odds({best: 0.9}, rest=0.6)):
        solution = plan(problem, scorer, config)
        assert solution.plan.skeleton == best
        assert [(a.plan, a.status, a.tried_in) for a in solution.statistics.attempts] == [
            (best, AttemptStatus.SUCCESS, AttemptPass.SECOND_TRY)
        ]
    # Odds 0.62 fall under 0.6 after two draws without a refinement: the next plan first.
    solution = plan(problem, _Odds({best: 0.62}, rest=0.6), config)
    assert solution.plan.skeleton == best
    tried = [a.plan for a in solution.statistics.attempts]
    assert tried[-1] == best and len(tried) > 1


class _First(Exception):
    """Raised from `on_start` to stop the planner at its first refinement."""


def _first_refined(problem, scorer, config) -> str:
    def stop(i, score, task_plan):
        raise _First(task_plan.skeleton)

    with pytest.raises(_First) as first:
        plan(problem, scorer, config, on_start=stop)
    return str(first.value)


def test_a_plan_pulling_a_door_no_goal_involves_is_set_aside():
    """Table-to-fridge seed 0: orange1 goes from table1 into fridge2. A model scoring a
    plan that also pulls fridge1's door highest still has the plans that pull only fridge2's
    doors refined first (unless `demote` is off, as for the paper's baseline)."""
    problem = generate_problem("table-to-fridge", 0)
    goal = "pick(orange1) place(orange1, fridge2::space1)"
    idle = f"pull(fridge1::door1) pull(fridge2::door1) {goal}"
    useful = f"pull(fridge2::door1) pull(fridge2::door2) {goal}"
    scorer = _Ranked({idle: 0.95, useful: 0.7})
    config = PlannerConfig.from_options(max_seconds=60.0)
    assert _first_refined(problem, scorer, config) == useful
    assert _first_refined(problem, scorer, replace(config, demote=False)) == idle


@pytest.fixture
def asked(monkeypatch) -> list[int]:
    """How many plans each K* search of the planner asked for (the real K* answers)."""
    from services.planner import batch_sorted

    sizes: list[int] = []
    real = batch_sorted.plan_topk

    def plan_topk(problem, k, **kwargs):
        sizes.append(k)
        return real(problem, k=k, **kwargs)

    monkeypatch.setattr(batch_sorted, "plan_topk", plan_topk)
    return sizes


def test_past_the_first_batch_k_star_is_asked_once_for_all_the_rest(asked):
    """One pick-place plan in the first batch (k=1), refused at the shut door; the next
    search asks for every plan up to k * max_batches at once, and the pull plan among them
    refines."""
    from services.planner.batch_sorted import batch_sizes
    from tests.builders import one_fridge_problem

    config = PlannerConfig(k=1, max_batches=3)
    solution = plan(one_fridge_problem(door_angle=0.0), BaselineScorer(), config)
    assert solution.statistics.success
    assert asked == [1, 3] == batch_sizes(config)
    assert solution.statistics.candidates[0] == "pick(tomato1) place(tomato1, fridge1::space1)"
    assert batch_sizes(PlannerConfig(k=100, max_batches=1)) == [100]


def test_a_batch_the_model_doubts_falls_back_to_its_order():
    """The authors' rule: a batch where at most one plan passes the threshold keeps every
    plan scored over the fallback floor; plans scored alike (1.0) or known (0 or 1) keep
    what they kept."""
    from services.planner.batch_sorted import FALLBACK, THRESHOLD, batch_floor

    config = PlannerConfig()
    assert batch_floor([0.4, 0.3, 0.01], config) == FALLBACK
    assert batch_floor([0.9, 0.3], config) == FALLBACK  # one passes
    assert batch_floor([0.9, 0.6, 0.3], config) == THRESHOLD
    assert batch_floor([1.0] * 5, config) == THRESHOLD  # the Baseline's
    assert batch_floor([1.0, 0.0, 0.0], config) == FALLBACK > 0.0  # the Oracle's zeros stay aside
    assert batch_floor([0.4, 0.3], replace(config, fallback=None)) == THRESHOLD


class _Doubted:
    """Scores every plan 0.3: under the threshold, all alike."""

    name = "doubted"

    def score(self, problem, plans):
        return [0.3] * len(plans)


def test_a_doubted_batch_is_refined_before_k_star_is_asked_for_more(asked):
    """Every plan scored 0.3: with the fallback the first batch's two plans are refined in
    turn and the pull plan refines without a second search; without it, they wait for
    K*'s further plans."""
    from tests.builders import one_fridge_problem

    problem = one_fridge_problem(door_angle=0.0)
    doubted = _Doubted()
    config = PlannerConfig(k=2, max_batches=3, max_seconds=60.0)  # K* has 2 plans, not all
    solution = plan(problem, doubted, config)
    assert solution.statistics.success and asked == [2]
    asked.clear()
    assert plan(problem, doubted, replace(config, fallback=None)).statistics.success
    assert asked == [2, 6]


def test_a_later_batch_keeps_the_threshold():
    """Its doubted plans go after the first batch's set-aside ones, which scored higher."""
    from services.planner.batch_sorted import THRESHOLD, batch_floor

    assert batch_floor([0.4, 0.3], PlannerConfig(), first=False) == THRESHOLD


def _tried(plan: str, score: float, status: AttemptStatus) -> PlanAttempt:
    return PlanAttempt(plan=plan, score=score, status=status, seconds=0.1)


def test_the_odds_of_a_retry_fall_with_each_failure_but_never_for_a_sure_plan():
    from services.planner.batch_sorted import FEASIBLE_FAILS, retry_odds

    assert retry_odds(0.5, 0) == 0.5
    assert retry_odds(0.5, 1) == pytest.approx(FEASIBLE_FAILS / (FEASIBLE_FAILS + 1))
    assert retry_odds(0.9, 2) < retry_odds(0.9, 1) < 0.9
    assert retry_odds(1.0, 5) == 1.0 and retry_odds(0.0, 1) == 0.0
    assert retry_odds(1.3, 1) == 1.0  # a score past 1 is read as sure


def test_the_tries_after_the_first_pass_go_likeliest_first():
    """Each plan once per later round; the likeliest try first (a plan scored 0.9 is tried a
    third time before one scored 0.3 a second: 0.9 after two failures is about 0.45),
    ties by round, then fewer recorded failures, then shorter; the plans a precheck
    refused after all the rest (its draws are the round's: it may pass another time)."""
    from services.planner.batch_sorted import retries

    pull = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"
    both = "pull(fridge1::door1) pull(fridge1::door2) pick(tomato1) place(tomato1, fridge1::space1)"
    direct = "pick(tomato1) place(tomato1, fridge1::space1)"
    regrasp = "pick(tomato1) place(tomato1, table1) pick(tomato1) place(tomato1, fridge1::space1)"
    attempts = [
        _tried(direct, 0.95, AttemptStatus.PRECHECK),
        _tried(both, 0.3, AttemptStatus.FAILURE),
        _tried(regrasp, 0.9, AttemptStatus.TIMEOUT),
        _tried(pull, 0.3, AttemptStatus.FAILURE),
        _tried(regrasp, 0.9, AttemptStatus.FAILURE),  # a second try: still one plan
    ]
    order = [(tp.skeleton, r) for _, tp, r in retries(attempts, 3)]
    assert order == [
        (regrasp, 1),
        (regrasp, 2),
        (pull, 1),  # the two at 0.3: the shorter first
        (both, 1),
        (pull, 2),
        (both, 2),
        (direct, 1),
        (direct, 2),
    ]
    fewer = {both: 0, pull: 2, regrasp: 1, direct: 0}
    order = [(tp.skeleton, r) for _, tp, r in retries(attempts, 2, lambda p: fewer[p.skeleton])]
    assert order == [(regrasp, 1), (both, 1), (pull, 1), (direct, 1)]  # fewer failures met first
    # scored alike (the Baseline's), the tries go round by round
    alike = [_tried(p, 1.0, AttemptStatus.FAILURE) for p in (both, pull)]
    assert [(tp.skeleton, r) for _, tp, r in retries(alike, 3)] == [
        (pull, 1),
        (both, 1),
        (pull, 2),
        (both, 2),
    ]


class _Sure:
    """Scores one plan 1.0 (a label the Oracle knows), every other 0.6."""

    name = "sure"

    def __init__(self, sure: str) -> None:
        self.sure = sure

    def score(self, problem, plans):
        return [1.0 if p.skeleton == self.sure else 0.6 for p in plans]


def test_a_plan_the_scorer_is_sure_of_is_tried_in_every_round_first():
    """On a problem whose every plan fails (a budget of two draws, fewer than any plan
    needs), the tries after the first pass follow `retries`: the sure plan, which the first
    pass reached only in K*'s second batch, in each round first, then the others, each plan
    once a round."""
    from services.planner.batch_sorted import retries

    problem = generate_problem("table-to-fridge", 1)
    sure = "pull(fridge2::door1) pull(fridge2::door2) pick(pepper1) place(pepper1, fridge2::space1)"
    config = PlannerConfig.from_options(plan_attempts=2, max_seconds=60.0)
    stats = plan(problem, _Sure(sure), replace(config, k=4, max_batches=2)).statistics
    assert not stats.success
    first = list(dict.fromkeys(a.plan for a in stats.attempts))
    n = len(first)
    assert first.index(sure) > 0  # K*'s second batch: the first pass tried it late
    later = [a.plan for a in stats.attempts[n:]]
    assert len(later) == n * (config.rounds - 1)  # every plan, every later round
    assert later[: config.rounds - 1] == [sure] * (config.rounds - 1)
    expected = [tp.skeleton for _, tp, _ in retries(stats.attempts[:n], config.rounds)]
    assert sorted(later) == sorted(expected)


@pytest.fixture
def refined_only(monkeypatch) -> set[str]:
    """The plans the real refiner refines; every other plan fails in sampling at once, so a
    test sees the planner's order without paying for refinement."""
    from services.planner import batch_sorted
    from services.planner.refinement.outcome import Refinement
    from shared.schemas.outcome import Sampler

    skeletons: set[str] = set()

    class Only(batch_sorted.Refiner):
        def refine(self, task_plan, budget=None, seed=None):
            if task_plan.skeleton in skeletons:
                return super().refine(task_plan, budget, seed)
            return Refinement(plan=task_plan, status=AttemptStatus.FAILURE, seconds=0.001,
                              attempts=30, failed_action=0, sampler=Sampler.BASE_POSE)  # fmt: skip

    monkeypatch.setattr(batch_sorted, "Refiner", Only)
    return skeletons


# Table-to-fridge seed 2: can1 from the table into fridge1. This plan runs out of draws with
# the refiner's own (seed 0) and refines with the next round's (seed 1).
_PROBLEM = ("table-to-fridge", 2)
_GOAL = "pick(can1) place(can1, fridge1::space1)"
_UNLUCKY = f"pull(fridge1::door1) {_GOAL}"


class _Odds(_Ranked):
    """Scores that are feasibility odds, as PIGI's: a table, the other plans `rest`."""

    probabilities = True

    def __init__(self, table: dict[str, float], rest: float = 0.3) -> None:
        super().__init__(table)
        self.rest = rest

    def score(self, problem, plans):
        return [self.table.get(p.skeleton, self.rest) for p in plans]


def test_early_retries_try_a_likely_plan_again_before_set_aside_ones(refined_only):
    """The best plan (0.95) fails its first try in sampling and the next (0.9) fails too;
    the rest are set aside (0.3). The best plan's odds after its failure (0.74) beat
    theirs, so with `early_retries` it is tried again (the next round's draws) before them
    and refines; without, every set-aside plan goes first."""
    from services.planner.batch_sorted import retry_odds

    problem = generate_problem(*_PROBLEM)
    refined_only.add(_UNLUCKY)
    assert retry_odds(0.95, 1) > 0.3
    config = PlannerConfig.from_options(max_seconds=60.0, early_retries=True)
    table = {_UNLUCKY: 0.95, _GOAL: 0.9}
    solution = plan(problem, _Odds(table), config)
    assert solution.plan.skeleton == _UNLUCKY
    assert [(a.plan, a.status, a.tried_in) for a in solution.statistics.attempts] == [
        (_UNLUCKY, AttemptStatus.TIMEOUT, AttemptPass.FIRST),
        (_GOAL, AttemptStatus.FAILURE, AttemptPass.FIRST),  # refined_only's stand-in
        (_UNLUCKY, AttemptStatus.SUCCESS, AttemptPass.EARLY_RETRY),
    ]
    # Off, or with scores that are no odds (a plain order), the retry waits for the rest.
    for scorer, early in ((_Odds(table), False), (_Ranked(table), True)):
        stats = plan(problem, scorer, replace(config, early_retries=early)).statistics
        assert stats.success and len(stats.attempts) > 10
        assert [a.plan for a in stats.attempts].count(_UNLUCKY) == 2
        assert stats.attempts[2].plan != _UNLUCKY
        # each try says which pass it was: the set-aside plans, then every plan again
        assert stats.attempts[-1].tried_in == AttemptPass.RETRY
        # the rest score 0.3 (under the threshold: set aside) as odds, 0.6 (over it) ranked
        expected = AttemptPass.SET_ASIDE if early is False else AttemptPass.FIRST
        assert stats.attempts[2].tried_in == expected


def test_the_plans_that_passed_the_threshold_go_before_an_early_retry(refined_only):
    """Every plan scores 0.6, over the threshold, and none is set aside (`demote` off): each
    has its first try before the failed best plan (odds 0.85) is tried again, the same
    tries as without early retries."""
    problem = generate_problem(*_PROBLEM)
    refined_only.add(_UNLUCKY)
    config = PlannerConfig.from_options(max_seconds=60.0, demote=False)
    scorer = _Odds({_UNLUCKY: 0.95}, rest=0.6)
    on = plan(problem, scorer, config).statistics
    off = plan(problem, scorer, replace(config, early_retries=False)).statistics
    assert on.success and off.success
    assert [(a.plan, a.status) for a in on.attempts] == [(a.plan, a.status) for a in off.attempts]
    assert len(on.attempts) == len(set(on.candidates)) + 1  # every first try, then the retry


def test_early_retries_are_on_by_default_and_job_options_and_the_clis_turn_them_off():
    from services.cli.main import _plan_config, build_parser
    from services.planner.jobs import planner_config
    from shared.schemas.jobs import JobRequest

    assert PlannerConfig.from_options().early_retries and PlanOptions().early_retries
    request = JobRequest(problem_set="table-to-fridge", seed=0,
                         options=PlanOptions(early_retries=False))  # fmt: skip
    assert not planner_config(request, {}).early_retries
    words = ["plan", "--problem-set", "table-to-fridge", "--seed", "0"]
    assert _plan_config(build_parser().parse_args(words)).early_retries
    args = build_parser().parse_args([*words, "--no-early-retries"])
    assert not _plan_config(args).early_retries
