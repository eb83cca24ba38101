"""The validator refuses what the refiner must never produce, and the planner never
reports a solution the validator refuses."""

import pytest

from services.planner import batch_sorted
from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.scoring import BaselineScorer
from services.planner.validator import Violation, validate
from shared.schemas.outcome import AttemptStatus
from shared.schemas.solution import MAX_ARM_STEP, MAX_BASE_STEP, MAX_BASE_TURN, MAX_DOOR_STEP
from tests.builders import one_fridge_problem


@pytest.fixture(scope="module")
def solved():
    solution = plan(one_fridge_problem(door_angle=0.0), BaselineScorer(), PlannerConfig(seed=0))
    assert solution.statistics.success
    return solution


def _long(solution, kind: str):
    return max((s for s in solution.segments if s.kind == kind), key=len)


def test_the_refiners_steps_are_within_the_bounds(solved):
    """Every consecutive pair of waypoints of every segment is one step at most."""
    import math

    for segment in solved.segments:
        for i in range(1, len(segment)):
            (b0, q0, d0), (b1, q1, d1) = segment.waypoint(i - 1), segment.waypoint(i)
            assert max(abs(u - v) for u, v in zip(q0, q1, strict=True)) <= MAX_ARM_STEP + 1e-9
            assert math.dist(b0[:2], b1[:2]) <= MAX_BASE_STEP + 1e-9
            assert abs(math.remainder(b1[2] - b0[2], 2 * math.pi)) <= MAX_BASE_TURN + 1e-9
            if d0 is not None:
                assert abs(d1 - d0) <= MAX_DOOR_STEP + 1e-9


def test_a_mid_segment_arm_jump_is_refused(solved):
    tampered = solved.model_copy(deep=True)
    motion = _long(tampered, "arm")
    middle = len(motion.arm) // 2
    q = list(motion.arm[middle])
    q[2] += 2.5  # the second Panda joint, past its limit
    motion.arm[middle] = tuple(q)
    with pytest.raises(Violation):
        validate(tampered)


def test_a_jump_within_the_limits_is_refused_as_a_step(solved):
    tampered = solved.model_copy(deep=True)
    motion = _long(tampered, "arm")
    middle = len(motion.arm) // 2
    q = list(motion.arm[middle])
    q[7] += 0.3 if q[7] < 0 else -0.3  # the wrist turns: no collision, just a jump
    motion.arm[middle] = tuple(q)
    with pytest.raises(Violation, match="in one step"):
        validate(tampered)


def test_an_arm_joint_beyond_its_limit_is_refused(solved):
    tampered = solved.model_copy(deep=True)
    motion = _long(tampered, "arm")
    q = list(motion.arm[-1])
    q[0] = -0.05  # the torso below its travel
    motion.arm[-1] = tuple(q)
    with pytest.raises(Violation, match="outside"):
        validate(tampered)


def test_a_door_beyond_its_limit_is_refused(solved):
    tampered = solved.model_copy(deep=True)
    pull = next(s for s in tampered.segments if s.kind == "pull")
    door = tampered.problem.scene.body("fridge1").links[0]
    pull.door_angles[-1] = door.joint.upper + 0.05
    with pytest.raises(Violation, match="outside"):
        validate(tampered)


def test_a_base_that_spins_in_one_step_is_refused(solved):
    tampered = solved.model_copy(deep=True)
    drive = _long(tampered, "base")
    middle = len(drive.base) // 2
    x, y, yaw = drive.base[middle]
    drive.base[middle] = (x, y, yaw + 0.5)
    with pytest.raises(Violation, match="turns"):
        validate(tampered)


def test_a_planted_violation_is_caught_and_the_search_goes_on(monkeypatch):
    """A refiner bug that moves an arm waypoint: the planner validates before reporting
    success, records that plan as invalid with the violation, and goes on."""
    real = batch_sorted.Refiner.refine
    planted = []

    def buggy(self, task_plan, *budget_and_seed):
        result = real(self, task_plan, *budget_and_seed)
        if result.success and not planted:
            motion = max((s for s in result.segments if s.kind == "arm"), key=len)
            q = list(motion.arm[len(motion.arm) // 2])
            q[2] += 2.5
            motion.arm[len(motion.arm) // 2] = tuple(q)
            planted.append(task_plan.skeleton)
        return result

    monkeypatch.setattr(batch_sorted.Refiner, "refine", buggy)
    solution = plan(one_fridge_problem(door_angle=0.0), BaselineScorer(), PlannerConfig(seed=0))
    statuses = [a.status for a in solution.statistics.attempts]
    assert AttemptStatus.INVALID in statuses
    invalid = solution.statistics.attempts[statuses.index(AttemptStatus.INVALID)]
    assert invalid.plan == planted[0] and invalid.violation
    assert "validator refused" in invalid.reason
    assert solution.statistics.success and statuses[-1] == AttemptStatus.SUCCESS
    validate(solution)


def test_the_refiner_refuses_a_held_item_grazing_deeper_than_its_margin():
    """What the refiner accepts, the validator must accept: a held item 0.75 mm into the
    table passes the validator's 1 mm tolerance but not the refiner's stricter check."""
    from services.planner.refinement.collision import Attachment, CollisionChecker
    from services.planner.refinement.kinematics import grasp_frame
    from services.planner.validator import PENETRATION
    from shared.world import World

    with World(one_fridge_problem().scene) as world:
        c = world.client
        item, table = world.body_ids["tomato1"], world.body_ids["table1"]
        x, y, z = c.getBasePositionAndOrientation(item)[0]

        def depth(height: float) -> float:
            c.resetBasePositionAndOrientation(item, (x, y, height), (0, 0, 0, 1))
            points = c.getClosestPoints(item, table, 0.01)
            return min(p[8] for p in points)

        lo, hi = z - 0.01, z + 0.005  # bisect for a penetration of 0.75 mm
        for _ in range(40):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if depth(mid) < -0.00075 else (lo, mid)
        assert -PENETRATION < depth(hi) < -0.0005
        world.robot.set_base(100, 100, 0)  # the robot far off: only the item can collide
        hand = c.invertTransform(*grasp_frame(world))
        held = Attachment("tomato1", c.multiplyTransforms(*hand, (x, y, hi), (0, 0, 0, 1)))
        assert not CollisionChecker(world).free(held, base_moved=False)


def test_what_a_segment_moves_is_checked_at_every_waypoint(solved):
    """After a segment's first waypoint only pairs with a moving body are checked: the
    robot, what it holds and the body whose door it swings must all be among them."""
    from services.planner.validator import Replay

    with Replay(solved) as replay:
        ids = replay.world.body_ids
        kinds = set()
        for step in replay.steps():
            segment = solved.segments[step.segment]
            moving = replay._moving(segment)
            assert {replay.base, replay.arm} <= moving
            if replay.held is not None:
                assert ids[replay.held.body] in moving
                kinds.add("held")
            if segment.door is not None:
                assert ids[segment.door.partition("::")[0]] in moving
                kinds.add("pull")
        assert kinds == {"held", "pull"}  # the plan pulls, picks and places


def _exhaustive(monkeypatch):
    from services.planner.validator import Replay

    every = Replay._contacts
    monkeypatch.setattr(Replay, "_contacts", lambda self, handle, moving=None: every(self, handle))


@pytest.mark.parametrize("kind", ["pull", "arm", "base", "approach"])
def test_checking_the_moving_pairs_finds_what_checking_every_pair_finds(solved, kind, monkeypatch):
    """Waypoints pushed into the scene mid-segment: the same verdict, word for word, as
    when every pair is checked at every waypoint."""
    verdicts = []
    for shift in (0.6, 1.0, -0.6):
        tampered = solved.model_copy(deep=True)
        segment = _long(tampered, kind)
        middle = len(segment) // 2
        if len(segment.base) > 1:
            x, y, yaw = segment.base[middle]
            segment.base[middle] = (x + shift, y, yaw)
        else:
            q = list(segment.arm[middle])
            q[1] += shift
            segment.arm[middle] = tuple(q)
        verdicts.append(tampered)
    with monkeypatch.context() as m:
        _exhaustive(m)
        expected = [_verdict(t) for t in verdicts]
    assert [_verdict(t) for t in verdicts] == expected
    assert any("collision" in v for v in expected)  # the tampering did reach into something


def _verdict(solution) -> str:
    try:
        validate(solution)
    except Violation as violation:
        return str(violation)
    return "valid"


def test_a_swinging_door_meets_what_stands_in_its_way_mid_segment(solved, monkeypatch):
    """No robot in the pair: the door, swung by the pull, hits an item set where the door
    passes halfway through its swing (clear of it at the segment's first waypoint)."""
    import numpy as np

    from shared.assets import FOODS
    from shared.schemas import Pose
    from shared.world import World

    pull = next(s for s in solved.segments if s.kind == "pull")
    halfway = len(pull.door_angles) // 2
    body, _, link = pull.door.partition("::")
    with World(solved.problem.scene) as world:
        world.set_door(pull.door, pull.door_angles[halfway])
        lo, hi = world.client.getAABB(world.body_ids[body], world.link_indices[(body, link)])
    x, y, z = ((a + b) / 2 for a, b in zip(lo, hi, strict=True))
    item = FOODS["food-01"].build("pepper9", {"r": 0.02}, Pose(x=x, y=y, z=z - 0.02),
                                  np.random.default_rng(0))  # fmt: skip
    blocked = solved.model_copy(deep=True)
    blocked.problem.scene.bodies.append(item)
    verdict = _verdict(blocked)
    assert f"(pull of action {pull.action}), waypoint {halfway}" in verdict
    assert verdict.endswith(f"collision: {pull.door} with pepper9")
    with monkeypatch.context() as m:
        _exhaustive(m)
        assert _verdict(blocked) == verdict


def test_the_arms_own_check_finds_what_every_pair_finds(solved):
    """Arm poses drawn within the joint limits, the robot far from everything: the pairs
    whose boxes meet find each self-collision that checking all pairs finds, and a pose
    found in collision is found so again (only clear poses are remembered)."""
    import numpy as np

    from services.planner.validator import Replay

    rng = np.random.default_rng(0)
    with Replay(solved) as replay:
        lower, upper = np.array(replay.arm_limits).T
        found = 0
        for _ in range(300):
            arm = tuple(rng.uniform(lower, upper))
            replay._set((100.0, 100.0, 0.0), arm, None, None)
            every = replay._robot_itself(every=True)
            assert replay._robot_itself() == every
            assert replay._robot_itself() == every  # asked again at the same pose
            found += bool(every)
    assert 30 < found < 270  # both kinds of pose were drawn


def test_a_folded_arm_mid_segment_is_refused(solved, monkeypatch):
    """An arm pose that folds into itself, planted mid-segment where the arm stands still
    (a base segment): refused, with the verdict checking every pair gives."""
    import numpy as np

    from services.planner.validator import Replay

    tampered = solved.model_copy(deep=True)
    segment = _long(tampered, "base")
    rng = np.random.default_rng(1)
    with Replay(solved) as replay:
        lower, upper = np.array(replay.arm_limits).T
        while True:
            arm = tuple(float(q) for q in rng.uniform(lower, upper))
            replay._set((100.0, 100.0, 0.0), arm, None, None)
            if replay._robot_itself(every=True):
                break
    middle = len(segment) // 2
    segment.arm = (
        [*segment.arm[:1]] * middle + [arm] + [*segment.arm[:1]] * (len(segment) - middle - 1)
    )
    verdict = _verdict(tampered)
    assert f"waypoint {middle}: collision: robot" in verdict
    with monkeypatch.context() as m:
        _exhaustive(m)
        assert _verdict(tampered) == verdict
