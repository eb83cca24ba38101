"""`FailedPrefixes`: which plans start with actions a refinement already failed on."""

from __future__ import annotations

from services.planner.failed_prefixes import FailedPrefixes
from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptStatus

PULL_PICK = TaskPlan.parse("pull(fridge1::door2) pick(can1) place(can1, fridge1::space1)")


def test_a_failure_at_an_action_covers_plans_that_start_with_the_same_actions():
    failed = FailedPrefixes()
    failed.record(PULL_PICK, AttemptStatus.FAILURE, 0)
    assert failed.extends_one(TaskPlan.parse("pull(fridge1::door2) pull(fridge1::door1)"))
    assert failed.extends_one(PULL_PICK)
    assert not failed.extends_one(TaskPlan.parse("pull(fridge1::door1) pull(fridge1::door2)"))
    assert not failed.extends_one(TaskPlan.parse("pick(can1) place(can1, fridge1::space1)"))


def test_the_prefix_ends_at_the_failed_action():
    failed = FailedPrefixes()
    failed.record(PULL_PICK, AttemptStatus.TIMEOUT, 1)
    assert not failed.extends_one(TaskPlan.parse("pull(fridge1::door2) pull(fridge1::door1)"))
    assert failed.extends_one(TaskPlan.parse("pull(fridge1::door2) pick(can1) place(can1, table1)"))


def test_outcomes_that_name_no_failed_step_teach_nothing():
    failed = FailedPrefixes()
    failed.record(PULL_PICK, AttemptStatus.INVALID, None)
    failed.record(PULL_PICK, AttemptStatus.SUCCESS, None)
    failed.record(PULL_PICK, AttemptStatus.FAILURE, None)
    assert len(failed) == 0 and not failed.extends_one(PULL_PICK)
