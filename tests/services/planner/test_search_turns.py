"""A plan's refinement run in turns (`refiner.Search`): stopped after some draws, other
plans refined in the same World between turns, it makes the same draws and ends as one
run at once; and the planner's `first_draws`, which runs each plan's search in turns."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from services.planner.batch_sorted import (
    FEASIBLE_HALF_DRAWS,
    PlannerConfig,
    Stopped,
    plan,
    stopped_odds,
)
from services.planner.refinement.refiner import Refiner
from services.planner.scoring import BaselineScorer
from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptPass, AttemptStatus
from tests.builders import one_fridge_problem

PICK_PLACE = "pick(tomato1) place(tomato1, fridge1::space1)"
PULL_PICK_PLACE = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"


def _same(a, b) -> bool:
    return (
        a.status == b.status
        and a.attempts == b.attempts
        and a.failed_action == b.failed_action
        and [x.model_dump() for x in a.bindings] == [x.model_dump() for x in b.bindings]
        and [x.model_dump() for x in a.segments] == [x.model_dump() for x in b.segments]
    )


@pytest.mark.parametrize("door_angle", [0.0, 1.4])
@pytest.mark.parametrize("seed", [0, 3])
def test_a_search_in_turns_ends_as_one_run_at_once(door_angle, seed):
    """Turns of one draw, with another plan refined between each: the same outcome, draws
    and trajectory as the refinement run at once; between turns the world is as found."""
    with Refiner(one_fridge_problem(door_angle=door_angle), seed=seed) as refiner:
        whole = refiner.refine(TaskPlan.parse(PULL_PICK_PLACE))
        found = refiner.world.state()
        search = refiner.search(TaskPlan.parse(PULL_PICK_PLACE))
        result = None
        while result is None:
            result = search.run(1)
            assert refiner.world.state() == found or result is not None
            refiner.refine(TaskPlan.parse(PICK_PLACE), seed=seed + 1)
        assert search.turns == result.attempts  # one draw a turn, and one to see it end
        assert _same(result, whole)
        assert search.run(5) is result  # an ended search stays ended


def test_a_failing_search_in_turns_fails_as_one_run_at_once():
    """The pick-place plan into the closed fridge: every draw fails; in turns of two its
    failure (action, sampler, parts) is the one run at once."""
    with Refiner(one_fridge_problem(door_angle=0.0), seed=0) as refiner:
        plain = refiner.refine(TaskPlan.parse(PICK_PLACE))
        search = refiner.search(TaskPlan.parse(PICK_PLACE))
        result = None
        while result is None:
            result = search.run(2)
    assert not result.success and _same(result, plain)
    assert (result.sampler, result.colliding) == (plain.sampler, plain.colliding)


def test_a_stopped_search_closed_leaves_the_world_as_it_is():
    with Refiner(one_fridge_problem(door_angle=0.0), seed=0) as refiner:
        found = refiner.world.state()
        search = refiner.search(TaskPlan.parse(PULL_PICK_PLACE))
        assert search.run(2) is None and search.draws == 2
        search.close()
        assert refiner.world.state() == found
        assert refiner.refine(TaskPlan.parse(PULL_PICK_PLACE)).success


def test_stopped_odds_fall_with_the_draws_made():
    assert stopped_odds(0.5, 0) == pytest.approx(0.5)
    assert stopped_odds(0.5, FEASIBLE_HALF_DRAWS) == pytest.approx(1 / 3)
    assert stopped_odds(0.9, 20) < stopped_odds(0.9, 10) < 0.9
    assert stopped_odds(1.0, 30) == 1.0 and stopped_odds(0.0, 5) == 0.0


@dataclass
class _Stopped:
    """What `Stopped` reads of a search: the draws it made; and it closes the rest."""

    draws: int
    closed: bool = False

    def close(self) -> None:
        self.closed = True


def test_stopped_searches_go_on_by_their_odds_or_their_scores():
    """With odds, the likeliest stopped search goes on while its odds beat the next plan's
    score; without, the first stopped whose score beats it. The rest are closed."""
    a, b, c = _Stopped(2), _Stopped(8), _Stopped(1)
    with Stopped(odds=True) as odds:
        odds.add(0.6, a)  # odds after 2 draws: 0.57
        odds.add(0.9, b)  # after 8: 0.84
        assert odds.next(above=0.85) is None
        assert odds.next(above=0.7) == (0.9, b)
        assert odds.next(above=0.6) is None
        assert odds.next() == (0.6, a)
        odds.add(0.5, c)
    assert c.closed and not a.closed
    with Stopped(odds=False) as plain:
        plain.add(1.0, a)
        plain.add(1.0, b)
        assert plain.next(above=1.0) is None
        assert plain.next() == (1.0, a)


def test_first_draws_run_a_plan_in_turns_and_never_draw_twice():
    """With `first_draws` under what the solution needs (a three-action plan takes three
    draws at least), the solution's search stops after its turn, is no failure, and goes
    on later to the very refinement the whole budget at once gives."""
    problem = one_fridge_problem(door_angle=0.0)
    config = PlannerConfig.from_options(max_seconds=60.0, first_draws=2)
    assert config.turn_draws == 2
    at_once = plan(problem, BaselineScorer(), PlannerConfig.from_options(max_seconds=60.0))
    solution = plan(problem, BaselineScorer(), config)
    stats = solution.statistics
    assert stats.success and solution.plan == at_once.plan
    (record,) = [a for a in stats.attempts if a.plan == solution.plan.skeleton]
    (whole,) = [a for a in at_once.statistics.attempts if a.plan == solution.plan.skeleton]
    assert record.tried_in == AttemptPass.SECOND_TRY and record.attempts == whole.attempts
    assert solution.bindings == at_once.bindings
    assert stats.infeasible_refined == len(
        [a for a in stats.attempts if a.status != AttemptStatus.SUCCESS]
    )
    again = plan(problem, BaselineScorer(), config).statistics
    assert [(a.plan, a.status, a.attempts) for a in again.attempts] == [
        (a.plan, a.status, a.attempts) for a in stats.attempts
    ]


def test_first_draws_at_or_over_the_budget_change_nothing():
    assert PlannerConfig.from_options(first_draws=None).turn_draws is None
    assert PlannerConfig.from_options(first_draws=30, plan_attempts=30).turn_draws is None
    assert PlannerConfig.from_options(first_draws=10, plan_attempts=30).turn_draws == 10


class _Odds:
    """Feasibility odds from a table (others 0)."""

    name = "odds"
    probabilities = True

    def __init__(self, table: dict[str, float]) -> None:
        self.table = table

    def score(self, problem, plans):
        return [self.table.get(p.skeleton, 0.0) for p in plans]


def test_a_search_left_stopped_is_recorded_with_its_draws_and_seconds():
    """Two plans of table-to-fridge 0 scored alike, in turns of two draws: they take turns
    by their odds until one refines; the other, still stopped, is recorded as such (no
    failure: not counted among the infeasible plans refined), and every second of
    refinement is in some attempt."""
    from services.planner.problems import generate_problem

    goal = "pick(orange1) place(orange1, fridge2::space1)"
    a = f"pull(fridge2::door1) pull(fridge2::door2) {goal}"
    b = f"pull(fridge2::door2) pull(fridge2::door1) {goal}"
    config = PlannerConfig.from_options(max_seconds=60.0, first_draws=2)
    solution = plan(generate_problem("table-to-fridge", 0), _Odds({a: 0.62, b: 0.6}), config)
    stats = solution.statistics
    assert stats.success and solution.plan.skeleton in (a, b)
    left = [r for r in stats.attempts if r.status == AttemptStatus.STOPPED]
    assert [r.plan for r in left] == [({a, b} - {solution.plan.skeleton}).pop()]
    assert 0 < left[0].attempts < config.budget.attempts and left[0].seconds > 0
    assert left[0].reason.startswith("stopped")
    ended = [
        r for r in stats.attempts if r.status not in (AttemptStatus.SUCCESS, AttemptStatus.STOPPED)
    ]
    assert stats.infeasible_refined == len(ended)
    assert sum(r.seconds for r in stats.attempts) == pytest.approx(stats.refinement_seconds)


def test_where_a_stopped_search_failed_so_far_demotes_the_plans_that_meet_it():
    from services.planner.failed_steps import FailedSteps
    from shared.domain.symbolic import ground

    problem = one_fridge_problem(door_angle=0.0)
    failed = FailedSteps(ground(problem))
    plan_ = TaskPlan.parse(PULL_PICK_PLACE)
    failed.record(plan_, AttemptStatus.STOPPED, 2, ["fridge1::door1"], None)
    assert failed.covers(plan_)
    failed.record(TaskPlan.parse(PICK_PLACE), AttemptStatus.STOPPED, None)  # nothing failed
    assert len(failed) == 1


def test_a_stopped_search_reads_as_where_its_draws_failed_so_far():
    from shared.schemas.outcome import Sampler, describe

    assert describe(AttemptStatus.STOPPED) == "stopped: its draws so far met no failure"
    line = describe(
        AttemptStatus.STOPPED, "place(tomato1, fridge1::space1)", 2, Sampler.APPROACH, ["table1"]
    )
    assert line == (
        "stopped: action 2 (place(tomato1, fridge1::space1)) failed its draws so far "
        "(approach, most); collisions with table1"
    )


def test_pigi_plan_says_when_a_search_stops_and_goes_on():
    import io

    from services.cli.main import PlanProgress
    from shared.schemas.solution import PlanAttempt

    out = io.StringIO()
    progress = PlanProgress(out)
    a, b = TaskPlan.parse(PULL_PICK_PLACE), TaskPlan.parse(PICK_PLACE)
    progress.started(1, 0.9, a)
    progress.started(1, 0.9, a)  # its next turn at once: nothing new to say
    progress.started(1, 0.6, b)
    progress.finished(PlanAttempt(plan=b.skeleton, score=0.6, status="precheck", seconds=0.01))
    progress.started(2, 0.9, a)
    progress.finished(PlanAttempt(plan=a.skeleton, score=0.9, status="success", seconds=0.5))
    lines = out.getvalue().splitlines()
    assert [line.split()[3:5] for line in lines if "score" in line] == [
        ["refining", "pull(fridge1::door1)"],
        ["refining", "pick(tomato1)"],
        ["going", "on"],
    ]
    assert lines[1].strip().startswith("stopped:") and lines[-1].strip().startswith("refined")


def test_a_refiner_closes_the_searches_left_stopped_before_its_world():
    with Refiner(one_fridge_problem(door_angle=0.0), seed=0) as refiner:
        search = refiner.search(TaskPlan.parse(PULL_PICK_PLACE))
        assert search.run(2) is None
    assert search._run.gi_frame is None  # closed while the world was still there
    assert refiner.world.client is None
