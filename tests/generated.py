"""Generated problems the planner's tests share: each (set, seed) generated once per test
process. Callers must not change what they get. Tests of the generators themselves
(determinism, digests) call `generate_problem` directly."""

from __future__ import annotations

from functools import cache

from services.planner.problems import generate_problem
from shared.schemas import Problem


@cache
def generated(problem_set: str, seed: int) -> Problem:
    return generate_problem(problem_set, seed)
