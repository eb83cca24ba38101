"""Problem generators, one per problem set, behind one registry."""

from __future__ import annotations

from services.planner.problems import fridges, kitchens
from services.planner.problems.errors import SamplingFailed, UnknownProblemSet
from shared.schemas import Problem

FRIDGES_SETS = tuple(fridges.SETS)
KITCHENS_SETS = tuple(kitchens.SETS)
PROBLEM_SETS = FRIDGES_SETS + KITCHENS_SETS
# The sets that plan, refine and validate end to end today (docs/kitchens.md); the
# stapler set generates and renders, and is not benchmarked.
REFINABLE_SETS = (
    "table-to-fridge",
    "fridge-to-fridge",
    "counter-to-pot",
    "counter-to-sink",
    "counter-to-storage",
    "pot-to-storage",
    "sink-to-storage",
)


def generate_problem(problem_set: str, seed: int) -> Problem:
    """The problem of `problem_set` for `seed`: the same seed always gives the same JSON."""
    if problem_set not in PROBLEM_SETS:
        raise UnknownProblemSet(
            f"unknown problem set {problem_set!r}; choose one of {', '.join(PROBLEM_SETS)}"
        )
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    if problem_set in fridges.SETS:
        return fridges.generate(fridges.SETS[problem_set], seed)
    return kitchens.generate(kitchens.SETS[problem_set], seed)


__all__ = [
    "FRIDGES_SETS",
    "KITCHENS_SETS",
    "PROBLEM_SETS",
    "REFINABLE_SETS",
    "SamplingFailed",
    "UnknownProblemSet",
    "generate_problem",
]
