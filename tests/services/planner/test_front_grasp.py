"""A goal item in a fridge is generated only where the grasp sampler can take it out, and the
sampler takes a box too wide to grasp straight in from the nearest heading that fits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.planner.problems import generate_problem
from services.planner.refinement.grasp import (
    FIT_JITTER,
    FIT_STEP,
    fitting_heading,
    front_graspable,
    inward_heading,
)
from shared.assets import ITEMS
from shared.assets.items import MAX_GRASP_WIDTH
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


CARTON = ITEMS["food-04"]
SQUARE = {"label": "milk carton", "x": 0.0282, "y": 0.0307, "z": 0.0558}  # 5.6 by 6.1 cm


def _span(asset, params, yaw: float, heading: float) -> float:
    return asset.width_across(params, heading + math.pi / 2 - yaw)


def test_a_box_at_45_degrees_in_a_fridge_is_taken_from_the_nearest_heading_that_fits():
    """Training seed 28's carton: too wide for the fingers straight in, and the end-on
    heading (48 degrees round) cannot get through the front. The sampler turns only as far
    as the fingers need, either way round (about 33 degrees one way, 23 the other)."""
    yaw = -0.8438
    assert _span(CARTON, SQUARE, yaw, 0.0) > MAX_GRASP_WIDTH
    rng = np.random.default_rng(0)
    turns = set()
    for _ in range(40):
        t = fitting_heading(CARTON, SQUARE, yaw, 0.0, rng)
        assert t is not None and _span(CARTON, SQUARE, yaw, t) <= MAX_GRASP_WIDTH
        assert 0.0 < abs(t) < math.radians(40)  # end-on would be 48 degrees round
        turns.add(t > 0)
    assert turns == {True, False}  # both ways round


def test_no_heading_nearer_the_drawn_one_fits_on_the_side_taken():
    rng = np.random.default_rng(1)
    for _ in range(200):
        yaw, theta = rng.uniform(-math.pi, math.pi, size=2)
        t = fitting_heading(CARTON, SQUARE, yaw, theta, rng)
        assert t is not None and _span(CARTON, SQUARE, yaw, t) <= MAX_GRASP_WIDTH
        turn = math.remainder(t - theta, 2 * math.pi)
        assert abs(turn) <= math.pi / 2 + FIT_JITTER
        side = math.copysign(1.0, turn)
        for k in range(int((abs(turn) - FIT_JITTER) / FIT_STEP)):
            assert _span(CARTON, SQUARE, yaw, theta + side * k * FIT_STEP) > MAX_GRASP_WIDTH


@pytest.mark.slow
def test_training_seed_28_is_solved_and_valid():
    """The seed no planner solved: every plan failed at this carton's pick."""
    from services.planner.batch_sorted import PlannerConfig, plan
    from services.planner.scoring import BaselineScorer
    from services.planner.validator import verdict

    problem = generate_problem("fridge-to-fridge", 28)
    solution = plan(problem, BaselineScorer(), PlannerConfig.from_options(max_seconds=120))
    assert solution.statistics.success and verdict(solution)
