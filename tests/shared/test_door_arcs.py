"""Where a pull takes a door's handle, and how near that comes to the door's open siblings."""

from __future__ import annotations

import math

import pytest

from services.planner.problems import generate_problem
from shared.domain.door_arcs import (
    FAR,
    handle_xy,
    hinge_frame,
    opening_floor,
    panel_distance,
    pull_clearance,
    pulls_before,
)
from shared.schemas import Pose, TaskPlan
from shared.world import World


def test_a_pull_opens_a_door_at_least_to_its_floor_and_never_past_its_limit():
    assert opening_floor(0.0, 2.0) == pytest.approx(1.2)
    assert opening_floor(1.0, 2.0) == pytest.approx(1.5)
    assert opening_floor(1.8, 2.0) == pytest.approx(2.0)


@pytest.mark.parametrize("seed", [0, 4])
def test_the_handle_and_panel_are_where_pybullet_puts_them(seed):
    """Panels and handles project exactly onto the floor for doors on vertical hinges: at
    several angles the handle bar is where PyBullet's link puts it, and a probe 10 cm past
    the panel's hinge edge (away from the handle, at the panel's mid-height) is as far from
    the door's link in PyBullet as `panel_distance` says (so the hinge's frame and the
    axis's sign are read as the World builds them)."""
    problem = generate_problem("fridge-to-fridge", seed)
    with World(problem.scene) as world:
        c = world.client
        radius = 0.005
        probe = c.createMultiBody(0, c.createCollisionShape(c.GEOM_SPHERE, radius=radius))
        for body in problem.scene.bodies:
            for door in body.doors:
                name = f"{body.name}::{door.name}"
                body_id = world.body_ids[body.name]
                link = world.link_indices[(body.name, door.name)]
                panel = door.shapes[0]
                # the panel's horizontal axis towards the hinge, and how far its edge is
                to_hinge = -panel.pose.x if abs(panel.pose.x) > abs(panel.pose.y) else 0.0
                axis = 0 if to_hinge else 1
                sign = math.copysign(1.0, to_hinge or -panel.pose.y)
                for angle in (0.0, 0.7, door.joint.upper):
                    world.set_door(name, angle)
                    state = c.getLinkState(body_id, link)
                    bar = door.shapes[1].pose
                    pos, _ = c.multiplyTransforms(state[4], state[5], bar.position, (0, 0, 0, 1))
                    assert handle_xy(body, door, angle) == pytest.approx(pos[:2], abs=1e-6)
                    frame = hinge_frame(body, door, angle).compose(panel.pose)
                    reach = panel.half_extents[axis] + 0.1
                    off = frame.compose(Pose(x=sign * reach) if axis == 0 else Pose(y=sign * reach))
                    c.resetBasePositionAndOrientation(probe, (off.x, off.y, frame.z), (0, 0, 0, 1))
                    near = c.getClosestPoints(probe, body_id, 1.0, -1, link)
                    measured = min(p[8] for p in near) + radius
                    assert panel_distance(body, door, angle, (off.x, off.y)) == pytest.approx(0.1)
                    assert measured == pytest.approx(0.1, abs=2e-3)


def test_a_point_beside_a_panel_is_as_far_as_it_stands_off():
    problem = generate_problem("fridge-to-fridge", 4)
    body = problem.scene.body("fridge2")
    door = body.doors[0]
    frame = hinge_frame(body, door, 0.4).compose(door.shapes[0].pose)
    hx = door.shapes[0].half_extents[0]
    off = frame.compose(Pose(x=hx + 0.2))
    assert panel_distance(body, door, 0.4, (off.x, off.y)) == pytest.approx(0.2)


def test_clearance_counts_open_siblings_and_the_ones_the_plan_pulled_before():
    """fridge2 of fridge-to-fridge 4: three doors, all shut. Nothing open beside a door's
    path gives FAR; a sibling pulled before comes near it (door3, above door1, reads as on
    its handle's path once pulled: a projection onto the floor). fridge1: a door open
    beside a shut one. A door not hinged vertically is not measured."""
    problem = generate_problem("fridge-to-fridge", 4)
    fridge2 = problem.scene.body("fridge2")
    door1 = fridge2.doors[0]
    assert all(d.joint.position == 0.0 for d in fridge2.doors)
    assert pull_clearance(fridge2, door1) == FAR
    assert pull_clearance(fridge2, door1, ["door3"]) < 0.01
    assert (
        0.0
        <= pull_clearance(fridge2, door1, ["door2", "door3"])
        <= min(pull_clearance(fridge2, door1, ["door2"]), pull_clearance(fridge2, door1, ["door3"]))
    )
    fridge1 = problem.scene.body("fridge1")
    open_door, shut_door = fridge1.doors  # door1 stands 0.78 rad open
    assert open_door.joint.position > 0.5 and shut_door.joint.position == 0.0
    assert pull_clearance(fridge1, shut_door) < FAR  # its open sibling is near its path
    assert pull_clearance(fridge1, open_door) == FAR  # its sibling is shut
    assert pull_clearance(fridge1, shut_door, ["door1"]) < FAR  # pulled, it stands open
    sideways = shut_door.joint.model_copy(update={"axis": (1.0, 0.0, 0.0)})
    assert pull_clearance(fridge1, shut_door.model_copy(update={"joint": sideways})) == FAR


def test_each_pull_knows_the_doors_of_its_body_pulled_before_it():
    plan = TaskPlan.parse(
        "pull(fridge2::door3) pull(fridge1::door1) pick(cheese1) pull(fridge2::door1) "
        "pull(fridge2::door3)"
    )
    assert pulls_before(plan.actions) == {
        0: ("fridge2::door3", frozenset()),
        1: ("fridge1::door1", frozenset()),  # another body's pull does not count
        3: ("fridge2::door1", frozenset({"door3"})),
        4: ("fridge2::door3", frozenset({"door1"})),  # nor the door's own earlier pull
    }
