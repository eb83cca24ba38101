"""The grasp-fit precheck (`fitting.py`): a pick no grasp could hold for its next place
fails before sampling, exactly where every draw of the grasp sampler would fail for width;
and `FailedSteps` sets aside every plan that makes the same pick for the same next place."""

from __future__ import annotations

import math

import pytest

from services.planner.batch_sorted import PlannerConfig
from services.planner.failed_steps import FailedSteps
from services.planner.problems import generate_problem
from services.planner.refinement.budget import Budget
from services.planner.refinement.context import Context
from services.planner.refinement.fitting import unfitting_pick
from services.planner.refinement.grasp import grasps, some_grasp_fits
from services.planner.refinement.refiner import Refiner
from services.planner.task_planning import plan_topk
from shared.domain.grasp_fit import unfit_for_fronts
from shared.domain.relations import locate
from shared.domain.symbolic import ground
from shared.schemas import Pose, TaskPlan
from shared.schemas.outcome import AttemptStatus, Sampler
from shared.world import World

# Training seed 71 of table-to-fridge: cheese1, the goal item, lies on table1 with its long
# side to the room. Into a fridge it is held by level side grasps only, and none spans it;
# set down on table2 (never back where it was taken from: the domain has no loops) it is
# taken again.
SEED = 71
STRAIGHT = "pick(cheese1) place(cheese1, fridge2::space1)"
REGRASP = "pick(cheese1) place(cheese1, table2) pick(cheese1) place(cheese1, fridge2::space1)"
STRAIGHT_39 = "pick(cheese1) place(cheese1, table1)"


def plan(text: str) -> TaskPlan:
    return TaskPlan.parse(text)


@pytest.fixture(scope="module")
def problem():
    return generate_problem("table-to-fridge", SEED)


def test_a_pick_no_grasp_fits_fails_before_sampling_naming_the_item(problem):
    with Refiner(problem) as refiner:
        result = refiner.refine(plan(f"pull(fridge2::door1) {STRAIGHT}"))
    assert result.status == AttemptStatus.PRECHECK
    assert (result.failed_action, result.sampler, result.colliding) == (
        1,
        Sampler.GRASP_WIDTH,
        ["cheese1"],
    )
    assert "no grasp fits cheese1" in result.reason()


def test_a_regrasp_or_another_next_place_passes_the_check(problem):
    with World(problem.scene) as world:
        assert unfitting_pick(world, list(plan(STRAIGHT).actions)) is not None
        assert unfitting_pick(world, list(plan(REGRASP).actions)) is None
        # onto a table it may be taken from above: grasps that fit any item
        assert (
            unfitting_pick(world, list(plan("pick(cheese1) place(cheese1, table2)").actions))
            is None
        )


@pytest.mark.parametrize("seed", range(5))
def test_where_the_check_refuses_every_draw_of_the_sampler_fails_for_width(problem, seed):
    with World(problem.scene) as world:
        pose = world.pose("cheese1")
        region = locate(problem.scene, "cheese1", pose)
        assert not some_grasp_fits(problem.scene, "cheese1", pose, region, True, False)
        ctx = Context.create(problem, world, Budget(), plan(STRAIGHT), seed)
        assert list(grasps(ctx, "cheese1", 0, into_space=True)) == []
        assert sum(n for (_, s), n in ctx.failures.items() if s == Sampler.GRASP_WIDTH) > 0
        # Turned a quarter round, its narrow side faces the room: the check and the draws agree.
        turned = Pose(x=pose.x, y=pose.y, z=pose.z, yaw=pose.yaw + math.pi / 2)
        world.set_pose("cheese1", turned)
        assert some_grasp_fits(problem.scene, "cheese1", turned, region, True, False)
        assert list(grasps(ctx, "cheese1", 0, into_space=True))


def test_a_refused_pick_sets_aside_every_plan_that_makes_it_for_the_same_place(problem):
    failed = FailedSteps(ground(problem))
    refused = plan(f"pull(fridge2::door1) {STRAIGHT}")
    failed.record(refused, AttemptStatus.PRECHECK, 1, ["cheese1"], Sampler.GRASP_WIDTH)
    assert failed.covers(plan(STRAIGHT))  # whatever the doors
    assert failed.covers(plan(f"pull(fridge1::door1) pull(fridge2::door1) {STRAIGHT}"))
    assert not failed.covers(plan(REGRASP))
    assert not failed.covers(plan("pick(cheese1) place(cheese1, fridge1::space1)"))
    # A sampled failure that ran out for width is keyed as any other: the doors count.
    sampled = FailedSteps(ground(problem))
    sampled.record(refused, AttemptStatus.TIMEOUT, 1, ["fridge2::door1"], Sampler.GRASP_WIDTH)
    assert not sampled.covers(plan(STRAIGHT))


def test_the_domain_has_such_an_item_set_down_and_taken_again_before_a_front(problem):
    """The symbolic layer reads the same rule (`grasp_fit.unfit_for_fronts`): the item
    starts `in-open`, as one taken out of a basin, so K* proposes no plan the check refuses."""
    task = ground(problem)
    assert ("in-open", "cheese1") in task.init
    assert not task.solves(plan(STRAIGHT))
    assert task.solves(plan(REGRASP))
    found = plan_topk(problem, k=20).plans
    assert found
    with World(problem.scene) as world:
        assert all(unfitting_pick(world, list(p.actions)) is None for p in found)


def test_items_a_side_grasp_carries_through_a_front_get_no_such_fact():
    for seed in range(5):
        problem = generate_problem("table-to-fridge", seed)
        assert unfit_for_fronts(problem) == set()
        assert not any(f[0] == "in-open" for f in ground(problem).init)


def test_the_papers_planner_does_not_know_it(problem):
    """`baseline-paper` (precheck off) plans on the domain without the fact, as the paper."""
    assert ground(problem, grasp_fit=False).solves(plan(STRAIGHT))
    found = plan_topk(problem, k=5, grasp_fit=False).plans
    assert found[0].skeleton == plan(STRAIGHT).skeleton
    assert PlannerConfig.from_options(planner="baseline-paper").precheck is False


def test_inside_a_fridge_too_the_check_refuses_only_where_every_draw_fails():
    """Training seed 39 of fridge-to-fridge: cheese1 (8.5 by 5 cm) stands inside fridge1.
    Turned round in place, wherever the check says no grasp fits, the sampler draws none."""
    problem = generate_problem("fridge-to-fridge", 39)
    refused = 0
    with World(problem.scene) as world:
        pose = world.pose("cheese1")
        region = locate(problem.scene, "cheese1", pose)
        for k in range(24):
            turned = Pose(x=pose.x, y=pose.y, z=pose.z, yaw=pose.yaw + k * math.pi / 12)
            world.set_pose("cheese1", turned)
            if some_grasp_fits(problem.scene, "cheese1", turned, region, False, False):
                continue
            refused += 1
            for seed in range(3):
                ctx = Context.create(problem, world, Budget(), plan(STRAIGHT_39), seed)
                assert list(grasps(ctx, "cheese1", 0)) == [], f"yaw step {k}, seed {seed}"
    assert refused > 0  # the long side to the front, where no heading in reach fits
