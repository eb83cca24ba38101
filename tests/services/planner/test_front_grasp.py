"""A goal item in a fridge is generated only where the grasp sampler can take it out."""

from __future__ import annotations

import math

from services.planner.problems import generate_problem
from services.planner.refinement.grasp import front_graspable, inward_heading
from shared.assets import ITEMS
from shared.domain.relations import locate

CHEESE = ITEMS["food-05"]
LONG = {"label": "cheese", "x": 0.0434, "y": 0.0275, "z": 0.0151}  # 8.7 cm by 5.5 cm


def test_a_long_box_with_its_long_side_to_the_front_cannot_be_taken_out():
    heading = 0.0  # coming straight in along +x
    assert front_graspable(CHEESE, LONG, 0.0, heading)  # end-on, pointing in
    assert front_graspable(CHEESE, LONG, math.pi, heading)  # end-on, the other end
    assert not front_graspable(CHEESE, LONG, math.pi / 2, heading)  # long side to the front
    assert not front_graspable(CHEESE, LONG, 1.45, heading)  # test seed 100047's cheese
    narrow = {**LONG, "x": 0.035}  # 7 cm: the fingers span it from the front
    assert front_graspable(CHEESE, narrow, math.pi / 2, heading)


def test_fridge_to_fridge_goal_items_are_generated_graspable():
    for seed in (100047, 94, 85):  # each drew an ungraspable goal item before the check
        problem = generate_problem("fridge-to-fridge", seed)
        item = problem.goal[0].args[0]
        body, region = problem.scene.body(item), locate(problem.scene, item)
        heading = inward_heading(problem.scene, region.name)
        assert front_graspable(ITEMS[body.asset.id], body.asset.params, body.pose.yaw, heading)
