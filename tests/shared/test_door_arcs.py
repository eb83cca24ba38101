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
)
from shared.schemas import Pose
from shared.world import World


def test_a_pull_opens_a_door_at_least_to_its_floor_and_never_past_its_limit():
    assert opening_floor(0.0, 2.0) == pytest.approx(1.2)
    assert opening_floor(1.0, 2.0) == pytest.approx(1.5)
    assert opening_floor(1.8, 2.0) == pytest.approx(2.0)


@pytest.mark.parametrize("seed", [0, 4])
def test_the_handle_and_panel_are_where_pybullet_puts_them(seed):
    """The top view is exact for doors on vertical hinges: the handle bar's position and
    the panel's corners agree with PyBullet's links at several angles (so the hinge's
    frame and the axis's sign are read as the World builds them)."""
    problem = generate_problem("fridge-to-fridge", seed)
    with World(problem.scene) as world:
        c = world.client
        for body in problem.scene.bodies:
            for door in body.doors:
                name = f"{body.name}::{door.name}"
                body_id = world.body_ids[body.name]
                link = world.link_indices[(body.name, door.name)]
                for angle in (0.0, 0.7, door.joint.upper):
                    world.set_door(name, angle)
                    state = c.getLinkState(body_id, link)
                    bar = door.shapes[1].pose
                    pos, _ = c.multiplyTransforms(state[4], state[5], bar.position, (0, 0, 0, 1))
                    assert handle_xy(body, door, angle) == pytest.approx(pos[:2], abs=1e-6)
                    lo, hi = c.getAABB(body_id, link)
                    panel = door.shapes[0]
                    frame = hinge_frame(body, door, angle).compose(panel.pose)
                    hx, hy = panel.half_extents[:2]
                    for sx in (-1, 1):
                        for sy in (-1, 1):
                            corner = frame.compose(Pose(x=sx * hx, y=sy * hy))
                            assert lo[0] - 1e-3 <= corner.x <= hi[0] + 1e-3
                            assert lo[1] - 1e-3 <= corner.y <= hi[1] + 1e-3
                            # a corner is on the panel: no distance to it
                            assert panel_distance(body, door, angle, (corner.x, corner.y)) < 1e-9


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
    path gives FAR; a sibling pulled before comes into it (door3 stands open across the
    path of door1's handle once pulled). fridge1: a door open beside a shut one."""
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
    assert not math.isnan(pull_clearance(fridge1, shut_door, ["door1"]))
