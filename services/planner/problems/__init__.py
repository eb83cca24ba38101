"""Problem generators, one per problem set, behind one registry."""

from __future__ import annotations

from services.planner.problems import fridges
from services.planner.problems.errors import SamplingFailed, UnknownProblemSet
from shared.schemas import Problem

PROBLEM_SETS = tuple(fridges.SETS)


def generate_problem(problem_set: str, seed: int) -> Problem:
    """The problem of `problem_set` for `seed`: the same seed always gives the same JSON."""
    if problem_set not in fridges.SETS:
        raise UnknownProblemSet(
            f"unknown problem set {problem_set!r}; choose one of {', '.join(PROBLEM_SETS)}"
        )
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return fridges.generate(fridges.SETS[problem_set], seed)


__all__ = ["PROBLEM_SETS", "SamplingFailed", "UnknownProblemSet", "generate_problem"]
