"""Refinement and the batch-sorted planner on the golden one-fridge problem."""

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.problems import generate_problem
from services.planner.refinement.refiner import Budget, Refiner
from services.planner.scoring import BaselineScorer, OracleScorer
from services.planner.validator import Violation, validate
from shared.schemas import Literal, TaskPlan
from shared.schemas.outcome import AttemptStatus, Sampler
from shared.schemas.solution import Solution
from tests.builders import one_fridge_problem

PICK_PLACE = "pick(tomato1) place(tomato1, fridge1::space1)"
PULL_PICK_PLACE = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"


@pytest.fixture(scope="module")
def solved() -> Solution:
    """The baseline planner on the closed-door problem: pick-place fails, the pull plan works."""
    return plan(one_fridge_problem(door_angle=0.0), BaselineScorer(), PlannerConfig(seed=0))


def test_placing_into_a_closed_fridge_fails_and_names_the_door():
    with Refiner(one_fridge_problem(door_angle=0.0), seed=0) as refiner:
        result = refiner.refine(TaskPlan.parse(PICK_PLACE))
    assert not result.success
    assert result.failed_action == 1
    assert "fridge1::door1" in result.colliding
    assert "fridge1::door1" in result.reason()


def test_a_plan_that_fails_at_its_first_action_spends_its_whole_budget():
    """No precheck, the item behind shut doors: every pick of it fails. With nothing
    before it to backtrack to, the first action draws until the plan's draws are out (the
    refiner before `first_action_draws` gave up after `samples_per_action`, most unspent)."""
    problem = generate_problem("fridge-to-fridge", 0)
    through = TaskPlan.parse("pick(bottle1) place(bottle1, fridge2::space1)")
    budget = Budget(seconds=600.0)  # only the draws bind
    with Refiner(problem, budget=budget, seed=0, precheck=False) as refiner:
        result = refiner.refine(through)
        early = refiner.refine(
            through,
            budget=replace(budget, first_action_draws=budget.samples_per_action),
        )
    assert (result.status, result.failed_action) == (AttemptStatus.TIMEOUT, 0)
    assert result.attempts == budget.attempts + 1  # the draw that found the budget out
    assert (early.status, early.attempts) == (AttemptStatus.FAILURE, budget.samples_per_action)


def test_a_door_half_open_that_still_blocks_fails():
    with Refiner(one_fridge_problem(door_angle=0.3), seed=0) as refiner:
        result = refiner.refine(TaskPlan.parse(PICK_PLACE))
    assert not result.success
    assert "fridge1::door1" in result.colliding


def test_pull_pick_place_succeeds_and_validates(solved):
    stats = solved.statistics
    assert stats.success
    assert [a.plan for a in stats.attempts] == [PICK_PLACE, PULL_PICK_PLACE]
    assert stats.attempts[0].status == AttemptStatus.PRECHECK
    assert stats.attempts[0].colliding == ["fridge1::door1"]
    assert stats.infeasible_refined == 1
    assert solved.plan.skeleton == PULL_PICK_PLACE
    assert solved.bindings[0].door_angle > 1.0  # the door is left open
    validate(solved)  # raises on any violation


def test_the_validator_rejects_a_waypoint_moved_into_a_wall(solved):
    tampered = solved.model_copy(deep=True)
    motion = next(s for s in tampered.segments if s.kind == "base" and len(s.base) > 4)
    middle = len(motion.base) // 2
    fridge = tampered.problem.scene.body("fridge1").pose
    motion.base[middle] = (fridge.x, fridge.y, 0.0)  # the base parked inside the fridge
    with pytest.raises(Violation, match="collision"):
        validate(tampered)


def test_the_validator_rejects_a_broken_grasp(solved):
    tampered = solved.model_copy(deep=True)
    for segment in tampered.segments:
        if segment.held:
            segment.held = None  # the item is never carried: the goal cannot hold
    with pytest.raises(Violation):
        validate(tampered)


def test_oracle_refines_only_plans_labelled_feasible():
    problem = one_fridge_problem(door_angle=0.0)
    oracle = OracleScorer({"table-to-fridge:0": {PULL_PICK_PLACE: 1.0}})
    solution = plan(problem, oracle, PlannerConfig(seed=0))
    assert solution.statistics.success
    assert [a.plan for a in solution.statistics.attempts] == [PULL_PICK_PLACE]


def _outcomes(tmp_path, name: str) -> list[tuple[str, str]]:
    problem = tmp_path / "p.json"
    problem.write_text(one_fridge_problem(door_angle=0.0).model_dump_json())
    out = tmp_path / f"{name}.json"
    # The time cap is lifted so that only the work budget (attempts, samples, motion checks)
    # binds: a loaded machine must not turn a failure into a timeout.
    command = [sys.executable, "-m", "services.cli.main", "plan", str(problem)]
    done = subprocess.run(
        [*command, "--plan-seconds", "600", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    attempts = json.loads(out.read_text())["statistics"]["attempts"]
    return [(a["plan"], a["status"]) for a in attempts]


@pytest.mark.slow
def test_same_seed_and_budget_give_the_same_outcome_sequence(tmp_path):
    assert _outcomes(tmp_path, "a") == _outcomes(tmp_path, "b")


def test_self_collision_pairs_left_out_never_meet():
    """The arm link pairs the checker skips stay apart over random configurations."""

    from services.planner.refinement.collision import SELF_PAIRS
    from services.planner.refinement.kinematics import joint_limits
    from shared.world import World
    from shared.world.robot import HAND_LINKS

    skipped = [
        (a, b)
        for a in range(1, 12)
        for b in range(a + 3, 12)
        if (a, b) not in SELF_PAIRS and not {a, b} <= HAND_LINKS and 8 not in (a, b)
    ]
    rng = np.random.default_rng(7)
    with World(one_fridge_problem().scene) as world:
        lower, upper = joint_limits(world)
        arm = world.robot.arm_id
        for _ in range(2000):
            world.robot.set_arm(tuple(rng.uniform(lower, upper)))
            for a, b in skipped:
                points = world.client.getClosestPoints(arm, arm, 0.0, a, b)
                assert not any(p[8] < -1e-3 for p in points), (a, b)


def _with_cheese(yaw: float):
    """The golden problem with a long cheese (9 x 5 cm) on the table instead of the tomato,
    to be moved on the table."""
    from shared.assets import FOODS

    problem = one_fridge_problem(door_angle=0.0)
    scene = problem.scene
    tomato = scene.body("tomato1")
    cheese = FOODS["food-05"].build(
        "cheese1",
        {"x": 0.045, "y": 0.025, "z": 0.02},
        tomato.pose.model_copy(update={"yaw": yaw}),
        np.random.default_rng(0),
    )
    bodies = [b for b in scene.bodies if b.name != "tomato1"] + [cheese]
    return problem.model_copy(
        update={
            "scene": scene.model_copy(update={"bodies": bodies}),
            "goal": [Literal(predicate="On", args=("cheese1", "table1"))],
        }
    )


def _opening_yaw(grasp: str) -> float:
    """The direction the fingers close along, from a grasp name: "top-<yaw>" closes along
    <yaw>; "side-<heading>-tilt-<t>" closes across the heading."""
    kind, angle = grasp.split("-", 1)
    if kind == "top":
        return float(angle)
    return float(angle.rsplit("-tilt-", 1)[0]) + math.pi / 2


@pytest.mark.parametrize("yaw", [0.0, 1.0, math.pi / 2])
@pytest.mark.parametrize("seed", [0, 2])
def test_a_long_item_is_grasped_across_its_narrow_side(yaw, seed):
    """The fingers open to 8 cm: a 9 cm cheese is taken end-on or from above, the base
    drives up to it with the item still on the table, and the validator accepts it."""
    from shared.assets import FOODS
    from shared.assets.food import MAX_GRASP_WIDTH

    problem = _with_cheese(yaw)
    with Refiner(problem, seed=seed) as refiner:
        result = refiner.refine(TaskPlan.parse("pick(cheese1) place(cheese1, table1)"))
    assert result.success, result.reason()
    cheese = problem.scene.body("cheese1").asset.params
    across = _opening_yaw(result.bindings[0].grasp) - yaw
    assert FOODS["food-05"].width_across(cheese, across) <= MAX_GRASP_WIDTH
    solution = Solution(
        problem=problem,
        planner="baseline",
        plan=result.plan,
        bindings=result.bindings,
        segments=result.segments,
    )
    validate(solution)


def test_width_across_a_box_and_a_round_item():
    from shared.assets import FOODS

    cheese = {"x": 0.045, "y": 0.025, "z": 0.02}
    assert FOODS["food-05"].width_across(cheese, 0.0) == pytest.approx(0.09)
    assert FOODS["food-05"].width_across(cheese, math.pi / 2) == pytest.approx(0.05)
    assert FOODS["food-01"].width_across({"r": 0.03}, 1.234) == pytest.approx(0.06)


def test_a_shut_front_fails_the_plan_before_any_sampling():
    with Refiner(one_fridge_problem(door_angle=0.0), seed=0) as refiner:
        result = refiner.refine(TaskPlan.parse(PICK_PLACE))
    assert result.attempts == 0 and result.status == AttemptStatus.PRECHECK
    assert result.sampler == Sampler.OPENING and result.colliding == ["fridge1::door1"]
    assert "shut by fridge1::door1" in result.reason()


@pytest.mark.parametrize("door_angle", [1.3, 1.9])
def test_an_open_door_does_not_shut_the_front(door_angle):
    """The check only stops what no sample could pass: with the door open the same plan
    refines (and the pull plan is never stopped: its door is taken at its most open)."""
    problem = one_fridge_problem(door_angle=door_angle)
    with Refiner(problem, seed=0) as refiner:
        result = refiner.refine(TaskPlan.parse(PICK_PLACE))
    assert result.success, result.reason()


def test_a_pulled_handle_sits_between_the_fingers_with_ik_slack_to_spare(solved):
    """The validator's "hand at the handle" must hold for any IK solution the refiner accepts:
    the fingers' distance to the handle, plus the IK tolerance, stays within its reach."""
    from services.planner.refinement.kinematics import POSITION_TOLERANCE
    from services.planner.validator import FINGERS, HANDLE_REACH
    from shared.world import World

    pull = next(s for s in solved.segments if s.kind == "pull")
    base, arm, angle = pull.waypoint(0)
    with World(solved.problem.scene) as world:
        world.robot.set_base(*base)
        world.robot.set_arm(arm)
        world.set_door(pull.door, angle)
        body, _, link = pull.door.partition("::")
        door = (world.body_ids[body], world.link_indices[(body, link)])
        for finger in FINGERS:
            points = world.client.getClosestPoints(
                world.robot.arm_id, door[0], 0.2, finger, door[1]
            )
            assert min(p[8] for p in points) + POSITION_TOLERANCE <= HANDLE_REACH


def test_a_placement_blocked_again_is_blamed_again():
    """Each blocked placement draw counts once more against what blocks it, so a failure
    that kept placing into an occupied spot names the occupant among its most seen parts."""
    from services.planner.refinement.budget import Budget
    from services.planner.refinement.context import Context
    from services.planner.refinement.place import _blocked
    from shared.schemas import Pose
    from shared.world import World

    problem = one_fridge_problem(door_angle=2.0)
    with World(problem.scene) as world:
        ctx = Context.create(problem, world, Budget(), TaskPlan.parse(PICK_PLACE), seed=0)
        into_the_table = Pose(x=0.35, y=0.3, z=0.69)
        for _ in range(3):
            assert _blocked(ctx, "tomato1", into_the_table) == ["table1"]
        assert ctx.checker.seen == {"table1": 3}
        assert _blocked(ctx, "tomato1", Pose(x=0.25, y=0.3, z=0.75)) == []


def test_an_approach_line_is_checked_as_it_is_solved():
    """The straight line into a grasp: checked piece by piece as its IK waypoints are
    solved. Valid throughout, it is the line solving every waypoint and then joining them
    gives; blocked at its start, no further waypoint is solved."""
    from services.planner.refinement.arm import APPROACH, _cartesian_line, line_targets
    from services.planner.refinement.budget import Budget
    from services.planner.refinement.context import Context
    from services.planner.refinement.frames import offset
    from services.planner.refinement.kinematics import NOMINAL_SEEDS, grasp_frame
    from services.planner.refinement.motion import interpolate
    from shared.schemas.solution import MAX_ARM_STEP
    from shared.world import World

    problem = one_fridge_problem(door_angle=2.0)
    with World(problem.scene) as world:
        ctx = Context.create(problem, world, Budget(), TaskPlan.parse(PICK_PLACE), seed=0)
        q_pre = NOMINAL_SEEDS[1]
        world.robot.set_arm(q_pre)
        pre, quat = grasp_frame(world)
        axis = np.array(world.client.getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]
        grasp = offset(pre, axis, APPROACH)  # the hand's own line, from where it stands
        targets = line_targets(grasp, axis, APPROACH)
        assert np.allclose(targets[0], pre) and np.allclose(targets[-1], grasp)
        line = _cartesian_line(ctx, quat, targets, q_pre, lambda q: True)
        assert line is not None
        waypoints = [q_pre]
        for target in targets[1:]:
            waypoints.append(ctx.ik.solve(target, quat, seed=waypoints[-1], restart=False))
        assert line == interpolate(waypoints, MAX_ARM_STEP)
        calls, checked = ctx.ik.calls, []
        blocked = _cartesian_line(ctx, quat, targets, q_pre, checked.append)
        assert blocked is None and len(checked) == 1 and ctx.ik.calls == calls


def test_a_hand_that_does_not_fit_is_refused_before_any_inverse_kinematics():
    """The free hand is tried at the grasp and along its line first: a grasp sunk into the
    table top is refused, blamed on the table, with no IK solved; a grasp in open air goes
    on to IK."""
    from services.planner.refinement import arm
    from services.planner.refinement.budget import Budget
    from services.planner.refinement.context import Context
    from services.planner.refinement.frames import gripper_orientation
    from shared.world import World

    problem = one_fridge_problem(door_angle=2.0)
    down, across = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
    quat = gripper_orientation(down, across)
    with World(problem.scene) as world:
        ctx = Context.create(problem, world, Budget(), TaskPlan.parse(PICK_PLACE), seed=0)
        base = (-0.25, 0.5, 0.0)
        sunk = (0.35, 0.5, 0.65)  # the table top is at 0.7, away from the fridge
        assert arm.reach(ctx, base, sunk, quat, down, 0, None, frozenset()) is None
        assert ctx.ik.calls == 0
        assert ctx.failures[(0, Sampler.APPROACH)] == 1
        assert ctx.checker.seen == {"table1": 1}
        world.robot.set_base(*base)
        assert ctx.checker.hand_free(
            [(sunk, quat)], None, frozenset({"table1"}), ctx.checker.scope()
        )
        arm.reach(ctx, base, (0.35, 0.5, 0.85), quat, down, 0, None, frozenset())
        assert ctx.ik.calls > 0


PICK_OUT = "pick(tomato1) place(tomato1, table1)"


def test_a_pick_no_hand_fits_is_refused_before_sampling():
    """The fridge's door stands 0.8 rad open: a bar thinner than the tomato passes the
    front (the opening check says nothing), the hand with its open fingers does not. The
    hand check refuses the pick at once, naming the door; refinement alone, without the
    prechecks, fails there too. Opened wider, or pulled first, the door is no refusal."""
    from tests.builders import tomato_in_the_fridge

    ajar = tomato_in_the_fridge(door_angle=0.8)
    with Refiner(ajar) as refiner:
        result = refiner.refine(TaskPlan.parse(PICK_OUT))
        pulled = refiner.refine(TaskPlan.parse(f"pull(fridge1::door1) {PICK_OUT}"))
    assert result.status == AttemptStatus.PRECHECK and result.sampler == Sampler.HAND
    assert result.failed_action == 0 and result.colliding[0] == "fridge1::door1"
    assert "no grasp's hand fits past fridge1::door1" in result.reason()
    assert pulled.sampler != Sampler.HAND  # the pulled door is left out of the check
    with Refiner(ajar, precheck=False) as refiner:
        assert not refiner.refine(TaskPlan.parse(PICK_OUT)).success
    with Refiner(tomato_in_the_fridge(door_angle=1.3)) as refiner:
        assert refiner.refine(TaskPlan.parse(PICK_OUT)).success
