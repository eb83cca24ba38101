"""`FailedSteps`: which plans take an action from a symbolic state where a refinement
already failed to take it."""

from __future__ import annotations

import pytest

from services.planner.failed_steps import FailedSteps
from services.planner.problems import generate_problem
from shared.domain.symbolic import ground
from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptStatus


def plan(text: str) -> TaskPlan:
    return TaskPlan.parse(text)


# table-to-fridge 0: orange1 on table1 goes into fridge2::space1; two fridges, two doors each.
GOAL = "pick(orange1) place(orange1, fridge2::space1)"
BOTH_DOORS = plan(f"pull(fridge2::door1) pull(fridge2::door2) {GOAL}")


@pytest.fixture(scope="module")
def task():
    return ground(generate_problem("table-to-fridge", 0))


def test_the_same_pulls_in_another_order_reach_the_failed_step(task):
    failed = FailedSteps(task)
    failed.record(BOTH_DOORS, AttemptStatus.TIMEOUT, 2)  # the pick, with both doors pulled
    assert failed.covers(BOTH_DOORS)
    assert failed.covers(plan(f"pull(fridge2::door2) pull(fridge2::door1) {GOAL}"))
    # Another set of pulled doors is another state: not covered.
    assert not failed.covers(plan(f"pull(fridge2::door1) {GOAL}"))
    assert not failed.covers(plan(f"pull(fridge2::door1) pull(fridge1::door1) {GOAL}"))
    assert not failed.covers(
        plan(f"pull(fridge2::door2) pull(fridge2::door1) pull(fridge1::door1) {GOAL}")
    )


def test_a_failed_pull_covers_only_plans_that_pull_it_from_the_same_state(task):
    """Pull orders matter geometrically (a partly open door can block its neighbour), and
    the state before a pull says which doors were already pulled."""
    failed = FailedSteps(task)
    failed.record(BOTH_DOORS, AttemptStatus.FAILURE, 1)  # pull(fridge2::door2) after door1
    assert failed.covers(
        plan(f"pull(fridge2::door1) pull(fridge2::door2) pull(fridge1::door1) {GOAL}")
    )
    assert not failed.covers(plan(f"pull(fridge2::door2) pull(fridge2::door1) {GOAL}"))
    assert not failed.covers(plan(f"pull(fridge2::door1) {GOAL}"))


def test_without_a_task_a_step_is_the_prefix():
    failed = FailedSteps()
    failed.record(BOTH_DOORS, AttemptStatus.FAILURE, 0)
    assert failed.covers(plan("pull(fridge2::door1) pull(fridge1::door1)"))
    assert not failed.covers(plan("pull(fridge2::door2) pull(fridge2::door1)"))
    failed = FailedSteps()
    failed.record(BOTH_DOORS, AttemptStatus.TIMEOUT, 2)
    assert not failed.covers(plan(f"pull(fridge2::door2) pull(fridge2::door1) {GOAL}"))


def test_a_plan_the_task_cannot_run_falls_back_to_its_prefix(task):
    failed = FailedSteps(task)
    bad = plan("place(orange1, table2) pick(orange1)")  # nothing held: not applicable
    failed.record(bad, AttemptStatus.FAILURE, 0)
    assert failed.covers(plan("place(orange1, table2) place(orange1, table1)"))
    assert not failed.covers(plan(GOAL))


def test_outcomes_that_name_no_failed_step_teach_nothing(task):
    failed = FailedSteps(task)
    failed.record(BOTH_DOORS, AttemptStatus.INVALID, None)
    failed.record(BOTH_DOORS, AttemptStatus.SUCCESS, None)
    failed.record(BOTH_DOORS, AttemptStatus.FAILURE, None)
    assert len(failed) == 0 and not failed.covers(BOTH_DOORS)


def test_a_step_that_failed_more_often_counts_more(task):
    failed = FailedSteps(task)
    other = plan(f"pull(fridge2::door1) {GOAL}")
    failed.record(BOTH_DOORS, AttemptStatus.TIMEOUT, 2)
    failed.record(
        plan(f"pull(fridge2::door2) pull(fridge2::door1) {GOAL}"), AttemptStatus.TIMEOUT, 2
    )
    failed.record(other, AttemptStatus.FAILURE, 2)
    assert failed.failures(BOTH_DOORS) == 2 and failed.failures(other) == 1
    assert failed.failures(plan(f"pull(fridge1::door1) {GOAL}")) == 0


def test_a_blamed_door_left_as_it_was_meets_the_failure_again(task):
    """The place failed with fridge2::door2 in the way: any plan that places there with
    that door as it was meets it again, whatever else it pulled; pulling it is a new try.
    (Without `frame`: the place's own fridge's other doors are left out too.)"""
    failed = FailedSteps(task, frame=False)
    failed.record(
        plan(f"pull(fridge2::door1) {GOAL}"), AttemptStatus.TIMEOUT, 2, ["fridge2::door2"]
    )
    assert failed.covers(plan(GOAL))
    assert failed.covers(plan(f"pull(fridge1::door1) pull(fridge2::door1) {GOAL}"))
    assert not failed.covers(plan(f"pull(fridge2::door2) {GOAL}"))
    assert not failed.covers(BOTH_DOORS)
    # Another action is another step.
    assert not failed.covers(plan("pick(orange1) place(orange1, fridge2::space2)"))
    # Without blame the same failure covers its own state only.
    plain = FailedSteps(task, blame=False)
    plain.record(plan(f"pull(fridge2::door1) {GOAL}"), AttemptStatus.TIMEOUT, 2, ["fridge2::door2"])
    assert plain.covers(plan(f"pull(fridge2::door1) {GOAL}")) and not plain.covers(plan(GOAL))


def test_parts_no_plan_can_change_leave_the_whole_state_as_the_step(task):
    """A table, a fridge body and the item being moved are not things another plan can
    change before the step: blamed alone, the failure keys on the whole state."""
    failed = FailedSteps(task)
    failed.record(
        plan(f"pull(fridge2::door1) {GOAL}"),
        AttemptStatus.FAILURE,
        2,
        ["table1", "fridge2", "orange1", "robot"],
    )
    assert failed.covers(plan(f"pull(fridge2::door1) {GOAL}"))
    assert not failed.covers(plan(GOAL))
    assert not failed.covers(plan(f"pull(fridge1::door1) pull(fridge2::door1) {GOAL}"))


def test_failures_met_are_counted_once_each_as_they_come(task):
    failed = FailedSteps(task)
    blocked = plan(f"pull(fridge1::door1) {GOAL}")
    failed.record(plan(GOAL), AttemptStatus.PRECHECK, 1, ["fridge2::door1", "fridge2::door2"])
    assert failed.failures(blocked) == 1
    failed.record(blocked, AttemptStatus.TIMEOUT, 1, ["fridge1::door2"])
    assert failed.failures(blocked) == 2  # the new failure is looked at on the next ask
    assert failed.failures(plan(f"pull(fridge2::door1) {GOAL}")) == 1


def test_a_blamed_place_counts_the_doors_of_the_space_it_goes_into(task):
    """The place into fridge2 failed blaming fridge1's door (hit most on the way): a plan
    that placed there with fridge2's own doors as they were meets it again, one that
    pulled another of fridge2's doors reaches in another way."""
    failed = FailedSteps(task)
    tried = plan(f"pull(fridge2::door1) pull(fridge1::door1) {GOAL}")
    failed.record(tried, AttemptStatus.TIMEOUT, 3, ["fridge1::door1", "fridge1"])
    assert failed.covers(plan(f"pull(fridge1::door1) pull(fridge2::door1) {GOAL}"))  # a twin
    assert not failed.covers(plan(f"pull(fridge2::door1) pull(fridge2::door2) {GOAL}"))
    assert not failed.covers(
        plan(f"pull(fridge2::door2) pull(fridge2::door1) pull(fridge1::door1) {GOAL}")
    )
    assert not failed.covers(plan(f"pull(fridge2::door1) {GOAL}"))  # the blamed door shut
    # Keyed on the blamed door alone, the plan that also pulled fridge2's other door met it.
    blamed = FailedSteps(task, frame=False)
    blamed.record(tried, AttemptStatus.TIMEOUT, 3, ["fridge1::door1", "fridge1"])
    assert blamed.covers(
        plan(f"pull(fridge2::door2) pull(fridge2::door1) pull(fridge1::door1) {GOAL}")
    )


def test_a_blamed_pick_counts_the_doors_of_the_space_it_takes_from():
    """fridge-to-fridge 6: bottle1 goes from fridge2 (two doors) into fridge1. A pick out
    of fridge2 that failed blaming fridge1's door keys on fridge2's doors too."""
    task = ground(generate_problem("fridge-to-fridge", 6))
    move = "pick(bottle1) place(bottle1, fridge1::space1)"
    tried = plan(f"pull(fridge2::door1) pull(fridge1::door1) pull(fridge1::door2) {move}")
    failed = FailedSteps(task)
    failed.record(tried, AttemptStatus.TIMEOUT, 3, ["fridge1::door1"])
    assert failed.covers(
        plan(f"pull(fridge1::door1) pull(fridge2::door1) pull(fridge1::door2) {move}")
    )
    other_door = plan(
        f"pull(fridge2::door1) pull(fridge2::door2) pull(fridge1::door1) pull(fridge1::door2) "
        f"{move}"
    )
    assert not failed.covers(other_door)
    blamed = FailedSteps(task, frame=False)
    blamed.record(tried, AttemptStatus.TIMEOUT, 3, ["fridge1::door1"])
    assert blamed.covers(other_door)
