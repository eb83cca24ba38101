from pathlib import Path

import pytest

from shared.domain.relations import locate
from shared.schemas import Pose
from shared.world import NoRobot, World
from tests.builders import one_fridge_problem


@pytest.fixture
def world():
    with World(one_fridge_problem().scene) as w:
        yield w


def test_builds_every_body_with_its_doors(world):
    assert set(world.body_ids) == {"table1", "fridge1", "tomato1"}
    assert world.door_angle("fridge1::door1") == pytest.approx(0.0)
    world.set_door("fridge1::door1", 1.2)
    assert world.door_angle("fridge1::door1") == pytest.approx(1.2)


def test_initial_scene_is_collision_free(world):
    assert world.collisions() == []


def test_overlap_is_reported_by_name(world):
    world.set_pose("tomato1", Pose(x=0.35, y=0.0, z=0.68))  # sunk into the table top
    assert ("table1", "tomato1") in world.collisions()


def test_an_opened_door_is_its_own_collision_part(world):
    world.set_pose("tomato1", Pose(x=0.0, y=-0.38, z=0.702))  # just in front of the fridge
    assert world.collisions() == []
    world.set_door("fridge1::door1", 1.0)
    assert ("fridge1::door1", "tomato1") in world.collisions()


def test_a_swinging_door_names_what_it_meets_and_not_its_own_carcass(world):
    world.set_pose("tomato1", Pose(x=0.0, y=-0.38, z=0.702))  # in the door's swing
    assert set(world.door_hits("fridge1::door1")) == set()
    world.set_door("fridge1::door1", 1.0)
    assert set(world.door_hits("fridge1::door1")) == {"tomato1"}
    world.set_pose("tomato1", Pose(x=0.25, y=0.3, z=0.701))  # back on the table
    assert set(world.door_hits("fridge1::door1")) == set()


def test_saved_restores_the_state_even_after_an_error(world):
    before = world.state()
    with pytest.raises(RuntimeError), world.saved():
        world.set_door("fridge1::door1", 1.5)
        world.set_pose("tomato1", Pose(x=0.2, y=0.2, z=0.9, yaw=1.0))
        world.robot.set_base(0.5, 0.5, 1.0)
        raise RuntimeError("boom")
    after = world.state()
    assert after.doors == pytest.approx(before.doors)
    assert after.poses["tomato1"].position == pytest.approx(before.poses["tomato1"].position)
    assert after.robot_base == pytest.approx(before.robot_base)


def test_a_world_without_the_robot_has_its_bodies_and_state_but_no_robot():
    with World(one_fridge_problem().scene, with_robot=False) as world:
        assert set(world.body_ids) == {"table1", "fridge1", "tomato1"}
        with pytest.raises(NoRobot, match="with_robot=False"):
            world.robot  # noqa: B018
        assert world.collisions() == []
        before = world.state()
        assert before.robot_base is None and before.robot_arm is None
        with world.saved():
            world.set_door("fridge1::door1", 1.0)
        assert world.door_angle("fridge1::door1") == pytest.approx(0.0)


def test_worlds_do_not_share_a_client():
    problem = one_fridge_problem()
    with World(problem.scene) as a, World(problem.scene) as b:
        a.set_door("fridge1::door1", 1.0)
        assert b.door_angle("fridge1::door1") == pytest.approx(0.0)


def test_relations_locate_items():
    problem = one_fridge_problem()
    assert locate(problem.scene, "tomato1").name == "table1"
    inside = problem.scene.body("fridge1").pose.compose(Pose(x=0.0, z=0.03))
    assert locate(problem.scene, "tomato1", inside).name == "fridge1::space1"


def test_the_floating_hand_is_the_arms_hand(world):
    """Placed by the arm's grasp frame, the free hand's links are where the arm's hand links
    are, as far from the scene's bodies, in any arm posture."""
    import numpy as np

    from services.planner.refinement.kinematics import grasp_frame, joint_limits

    c, arm, hand = world.client, world.robot.arm_id, world.hand
    lower, upper = joint_limits(world)
    rng = np.random.default_rng(0)
    compared = 0
    for _ in range(200):
        world.robot.set_base(*rng.uniform((-1.0, -1.0, -3.0), (0.5, 1.0, 3.0)))
        world.robot.set_arm(rng.uniform(lower, upper))
        hand.place(*grasp_frame(world))
        assert np.allclose(hand.grasp_frame()[0], grasp_frame(world)[0], atol=1e-9)
        for arm_link, hand_link in ((9, -1), (10, 0), (11, 1)):  # the hand, the fingers
            for body in world.body_ids.values():
                near = c.getClosestPoints(arm, body, 0.05, linkIndexA=arm_link)
                free = c.getClosestPoints(hand.body, body, 0.05, linkIndexA=hand_link)
                assert bool(near) == bool(free)
                if near:
                    compared += 1
                    assert min(p[8] for p in near) == pytest.approx(
                        min(p[8] for p in free), abs=1e-6
                    )
    hand.park()
    assert compared > 20
    assert world.collisions() == []  # parked, it meets nothing and is no part of the scene


def test_a_world_without_the_robot_has_no_hand():
    with World(one_fridge_problem().scene, with_robot=False) as w, pytest.raises(NoRobot):
        w.hand  # noqa: B018


def test_a_world_never_drawn_collides_as_one_that_is():
    """`visuals=False` leaves the robot's and the hand's meshes out: the same links and the
    same collision boxes, posed alike; the arm is drawn (if ever) by its collision meshes."""
    scene = one_fridge_problem().scene
    arm = (0.3, 0.2, -0.4, 0.1, -2.0, 0.3, 1.9, 0.5)

    def boxes(world: World) -> list:
        world.robot.set_arm(arm)
        c, ids = world.client, (*world.robot.body_ids, world.hand.body)
        return [
            v
            for b in ids
            for link in range(-1, c.getNumJoints(b))
            for corner in c.getAABB(b, link)
            for v in corner
        ]

    with World(scene) as drawn, World(scene, visuals=False) as bare:
        assert boxes(bare) == pytest.approx(boxes(drawn))

        def meshes(world: World) -> set[str]:
            data = world.client.getVisualShapeData(world.robot.arm_id)
            return {Path(d[4].decode()).parent.name for d in data if d[4]}

        assert "visual" in meshes(drawn)
        assert meshes(bare) == {"collision"}
