"""A storage goal the robot can never open is drawn again.

A goal space whose front its own doors shut (the opening check, nothing pulled) is reached
only through a pull of one of those doors first. Each such door's pull is refined alone
from the initial state, as the planner would refine it (the refiner, its default budget,
a fixed seed); when none refines, no plan reaches the space, and the problem is
unsolvable as drawn. The Kitchens generator then draws again (`counter-to-storage` seed 12
was such a problem: one leaf's pull arc took the robot into the next cabinet's open door,
and the other leaf's approach met the open leaf; 900 plans refused or failed).

The pulls are refined, not predicted: their outcome is what the planner would meet. A
door whose pull fails here by the draws alone would make a feasible problem drawn again;
the draws are the planner's own, so the same pull fails there first.
"""

from __future__ import annotations

import numpy as np

from services.planner.refinement.arm import SPACE_APPROACH
from services.planner.refinement.budget import Budget
from services.planner.refinement.opening import shut_opening
from services.planner.refinement.place import placement
from services.planner.refinement.refiner import Refiner
from shared.schemas import Action, ActionName, Problem, RegionKind, TaskPlan

SEED = 0  # the pulls' draws, and the opening check's placements


def unopenable_goal(problem: Problem, budget: Budget | None = None) -> str | None:
    """The first goal space that its doors shut and no door of which the robot can pull, or
    None. `budget`: the refiner's for the pulls (default: its own)."""
    scene = problem.scene
    rng = np.random.default_rng(SEED)
    with Refiner(problem, budget=budget, seed=SEED) as refiner:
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
            pulls = (TaskPlan.parse(f"pull({region.body}::{door.name})") for door in doors)
            if not any(refiner.refine(pull).success for pull in pulls):
                return space
    return None
