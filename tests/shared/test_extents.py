"""A part's extents in its own frame, and the `Extent` literals that carry them."""

from __future__ import annotations

import math

import pytest

from shared.domain.extents import body_extent, link_extent, region_extent, shapes_extent
from shared.domain.literals import init_literals
from shared.schemas import Pose
from shared.schemas.geometry import Box, Capsule, Cylinder, Sphere
from tests.builders import one_fridge_problem


def test_a_turned_box_and_a_cylinder_bound_their_footprints():
    quarter = Box(half_extents=(0.3, 0.1, 0.2), pose=Pose(yaw=math.pi / 2))
    assert shapes_extent([quarter]) == pytest.approx((0.2, 0.6, 0.4))
    eighth = Box(half_extents=(0.1, 0.1, 0.1), pose=Pose(yaw=math.pi / 4))
    assert shapes_extent([eighth])[0] == pytest.approx(0.2 * math.sqrt(2))
    can = Cylinder(radius=0.03, length=0.1, pose=Pose(x=0.5, z=0.05))
    ball = Sphere(radius=0.02, pose=Pose(x=-0.5))
    assert shapes_extent([can, ball]) == pytest.approx((1.05, 0.06, 0.12))
    pill = Capsule(radius=0.01, length=0.1)
    assert shapes_extent([pill]) == pytest.approx((0.02, 0.02, 0.12))


def test_extent_literals_size_every_body_door_and_region():
    problem = one_fridge_problem(0.0)
    scene = problem.scene
    plain = init_literals(problem, door_poses=True)
    sized = init_literals(problem, door_poses=True, sizes=True)
    extents = [lit for lit in sized if lit.predicate == "Extent"]
    assert [lit for lit in sized if lit.predicate != "Extent"] == plain
    named = [lit.args[0] for lit in extents]
    doors = scene.door_names()
    assert named == [
        "table1",
        "fridge1",
        *doors,
        "tomato1",
        *[r.name for r in scene.regions],
    ]
    by_name = {lit.args[0]: lit.args[1].values for lit in extents[: len(scene.bodies) + 1]}
    fridge = scene.body("fridge1")
    assert by_name["fridge1"] == pytest.approx(body_extent(fridge))
    assert by_name[doors[0]] == pytest.approx(link_extent(fridge.doors[0]))
    assert by_name["tomato1"] == pytest.approx((0.064, 0.064, 0.064), abs=1e-3)  # r 0.032
    space = scene.region("fridge1::space1")
    assert extents[-1].args[1].values == pytest.approx(region_extent(space))
    assert region_extent(space) == pytest.approx(tuple(2 * h for h in space.half_extents))
