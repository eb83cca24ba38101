"""A storage goal the robot cannot open is drawn again.

A goal space whose front its own doors shut (the opening check, nothing pulled) is reached
only through a pull of one of those doors first (the domain pulls no other body's doors).
Each such door's pull is refined alone from the initial state, as the planner refines it
(the refiner with its default budget), under up to TRIES seeds; when none refines in all
those tries (each a whole plan's budget of draws), the problem is one the planner solves,
if ever, by luck, and the Kitchens generator draws another kitchen. On the first 30 seeds
of the three storage sets it redraws 4 of 90: `counter-to-storage` 12 and 21 and
`pot-to-storage` 19, which the Baseline never solved (a pull arc into a neighbour's open
door; a wall cabinet's handles out of reach), and `sink-to-storage` 1, whose pull refined
under 0 of 8 seeds alone and once in the Baseline's first plan. One seed was not enough:
it redrew 3 problems more whose doors pull under 5-6 seeds of 8.
"""

from __future__ import annotations

import numpy as np

from services.planner.refinement.arm import SPACE_APPROACH
from services.planner.refinement.budget import Budget
from services.planner.refinement.opening import shut_opening
from services.planner.refinement.place import placement
from services.planner.refinement.refiner import Refiner
from shared.schemas import Action, ActionName, Problem, RegionKind, TaskPlan

SEED = 0  # the opening check's placements
TRIES = 8  # seeds under which each door's pull is refined before the space is given up


def unopenable_goal(problem: Problem, budget: Budget | None = None) -> str | None:
    """The first goal space that its doors shut and no door of which the robot can pull, or
    None. `budget`: the refiner's for the pulls (default: its own)."""
    scene = problem.scene
    rng = np.random.default_rng(SEED)
    with Refiner(problem, budget=budget) as refiner:
        for literal in problem.goal:
            if literal.predicate != "In":
                continue
            item, space = literal.args
            region = scene.region(space)
            doors = scene.body(region.body).doors
            if region.kind != RegionKind.SPACE or not doors:
                continue
            place = Action(name=ActionName.PLACE, args=(item, space))
            shut = shut_opening(
                refiner.world,
                [place],
                lambda obj, name: placement(scene, obj, name, rng),
                SPACE_APPROACH,
            )
            if shut is None:
                continue
            pulls = [TaskPlan.parse(f"pull({region.body}::{door.name})") for door in doors]
            tries = (refiner.refine(pull, seed=k) for k in range(TRIES) for pull in pulls)
            if not any(result.success for result in tries):
                return space
    return None
