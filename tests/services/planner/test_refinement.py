"""Refinement on the golden one-fridge problem (issue 3 is in progress: see docs/status)."""

from services.planner.refinement.refiner import Refiner
from shared.schemas import TaskPlan
from tests.builders import one_fridge_problem


def test_placing_into_a_closed_fridge_fails_and_names_the_door():
    with Refiner(one_fridge_problem(door_angle=0.0), seed=0) as refiner:
        result = refiner.refine(TaskPlan.parse("pick(tomato1) place(tomato1, fridge1::space1)"))
    assert not result.success
    assert result.failed_action == 1
    assert "fridge1::door1" in result.colliding
    assert "fridge1::door1" in result.reason()


def test_picking_from_the_table_is_refined_with_collision_free_motions():
    with Refiner(one_fridge_problem(door_angle=0.0), seed=0) as refiner:
        result = refiner.refine(TaskPlan.parse("pick(tomato1)"))
    assert result.success, result.reason()
    kinds = [s.kind for s in result.segments]
    assert kinds == ["base", "arm", "approach", "retreat", "arm"]
    assert result.segments[-1].held == "tomato1"
    assert result.bindings[0].grasp
