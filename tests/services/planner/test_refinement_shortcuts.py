"""The refiner's shortcuts: arm motions check only the bodies within the arm's reach, a
distance query is made only where bounding boxes meet, and an IK seed that stalls far from
its target is given up after one round."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.planner.refinement import collision, kinematics
from services.planner.refinement.collision import Attachment, CollisionChecker, Reach
from services.planner.refinement.kinematics import ArmIK, joint_limits
from shared.world import World
from tests.builders import one_fridge_problem

BASE = (-0.8, 0.0, 0.3)


@pytest.fixture(scope="module")
def world():
    with World(one_fridge_problem().scene) as world:
        world.robot.set_base(*BASE)
        yield world


def _box(world: World, centre, half_extents, yaw: float = 0.0) -> int:
    c = world.client
    shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=half_extents)
    quat = c.getQuaternionFromEuler((0.0, 0.0, yaw))
    return c.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=shape, basePosition=centre, baseOrientation=quat
    )


def test_no_arm_configuration_reaches_past_the_bound(world):
    """Walls standing just outside the reach radius, all round the mount's axis and over
    its top, are never touched over random arm configurations at any lift."""
    reach = Reach.of(world)
    c, arm = world.client, world.robot.arm_id
    mount = c.getLinkState(arm, 0)[4]
    low = mount[2] - c.getJointState(arm, 0)[0]
    walls = []
    for k in range(8):
        angle = k * math.pi / 4
        d = reach.radius + 0.011
        centre = (mount[0] + d * math.cos(angle), mount[1] + d * math.sin(angle), 1.5)
        walls.append(_box(world, centre, (0.01, 3.0, 3.0), angle))
    walls.append(
        _box(world, (mount[0], mount[1], low + reach.height + reach.radius + 0.011), (3, 3, 0.01))
    )
    try:
        lower, upper = joint_limits(world)
        rng = np.random.default_rng(3)
        for _ in range(1500):
            world.robot.set_arm(tuple(rng.uniform(lower, upper)))
            for wall in walls:
                assert not c.getClosestPoints(arm, wall, distance=0.0)
    finally:
        for wall in walls:
            c.removeBody(wall)


def test_bodies_out_of_reach_are_skipped_and_a_held_item_extends_the_reach(world):
    reach = Reach.of(world)
    c, arm = world.client, world.robot.arm_id
    mount = c.getLinkState(arm, 0)[4]
    checker = CollisionChecker(world)
    all_bodies = set(world.body_ids.values())
    assert set(checker.in_reach()) <= all_bodies
    assert world.body_ids["fridge1"] in checker.in_reach()  # right in front of the robot

    # A far body: move the tomato just beyond the radius, behind the robot.
    tomato = world.body_ids["tomato1"]
    with world.saved():
        far = (mount[0] - reach.radius - 0.1, mount[1], 0.8)
        c.resetBasePositionAndOrientation(tomato, far, (0, 0, 0, 1))
        assert tomato not in checker.in_reach()
        # A held item reaches farther by its extent from the grasp: the table, held as if
        # it were a long item, brings the tomato back within reach.
        held = Attachment("table1", ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
        assert tomato in checker.in_reach(held)


def test_checks_within_reach_agree_with_checks_of_everything(world):
    checker = CollisionChecker(world)
    scope = checker.in_reach()
    lower, upper = joint_limits(world)
    rng = np.random.default_rng(5)
    answers = []
    with world.saved():
        for _ in range(300):
            world.robot.set_arm(tuple(rng.uniform(lower, upper)))
            full = checker.free(base_moved=False)
            answers.append(full)
            assert checker.free(base_moved=False, bodies=scope) == full
    assert any(answers) and not all(answers)  # both kinds of configuration were met


def test_checks_of_meeting_boxes_only_agree_with_querying_every_pair(world, monkeypatch):
    """Random base poses, arm configurations and door angles, with and without a held item:
    the same parts collide whether or not queries are skipped where boxes do not meet, and
    skipping them makes fewer queries."""
    c = world.client
    checker = CollisionChecker(world)
    lower, upper = joint_limits(world)
    doors = world.scene.door_names()
    assert doors
    queries = {True: 0, False: 0}
    real_query, real_meet = c.getClosestPoints, collision.boxes_meet

    def counted(*args, **kwargs):
        queries[culled] += 1
        return real_query(*args, **kwargs)

    monkeypatch.setattr(c, "getClosestPoints", counted, raising=False)
    rng = np.random.default_rng(11)
    answers = []
    with world.saved():
        for i in range(400):
            world.robot.set_base(
                rng.uniform(-1.4, -0.4), rng.uniform(-0.8, 0.8), rng.uniform(-3, 3)
            )
            world.robot.set_arm(tuple(rng.uniform(lower, upper)))
            for door in doors:
                world.set_door(door, rng.uniform(-1.8, 1.8))
            held = (
                Attachment("tomato1", ((0.0, 0.0, 0.04), (0.0, 0.0, 0.0, 1.0))) if i % 2 else None
            )
            found = {}
            for culled in (True, False):
                meet = real_meet if culled else (lambda a, b: True)
                monkeypatch.setattr(collision, "boxes_meet", meet)
                found[culled] = (checker.robot_collisions(held), checker.free(held))
            assert found[True] == found[False]
            answers.append(found[True][1])
    assert any(answers) and not all(answers)
    assert queries[True] < 0.7 * queries[False]


def test_an_arm_motions_scope_agrees_with_checking_everything(world):
    """An arm motion takes the still bodies' boxes once (`CollisionChecker.scope`); with an
    item in the hand, which moves with the arm, its checks agree with full checks."""
    checker = CollisionChecker(world)
    lower, upper = joint_limits(world)
    rng = np.random.default_rng(13)
    held = Attachment("tomato1", ((0.0, 0.0, 0.04), (0.0, 0.0, 0.0, 1.0)))
    answers = []
    with world.saved():
        scope = checker.scope(held)
        assert world.body_ids["tomato1"] not in scope.still
        assert world.robot.base_id in scope.still
        for _ in range(300):
            world.robot.set_arm(tuple(rng.uniform(lower, upper)))
            full = checker.free(held, base_moved=False)
            answers.append(full)
            scoped = checker.free(held, base_moved=False, bodies=scope.bodies, still=scope.still)
            assert scoped == full
    assert any(answers) and not all(answers)


def test_a_seed_stalled_far_from_its_target_gets_one_round(world, monkeypatch):
    calls = []
    real = world.client.calculateInverseKinematics

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(world.client, "calculateInverseKinematics", counted, raising=False)
    ik = ArmIK(world, np.random.default_rng(0))
    start = (0.35, 0.0, 0.2, 0.0, -1.6, 0.0, 1.8, 0.785)
    with world.saved():
        assert ik._converge((BASE[0] + 3.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), start) is None
        assert len(calls) == 1
        monkeypatch.setattr(kinematics, "STALL_DISTANCE", math.inf)
        calls.clear()
        assert ik._converge((BASE[0] + 3.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), start) is None
        assert len(calls) == kinematics.ROUNDS
