"""The per-plan refinement budget, counted in work so outcomes do not depend on load."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Budget:
    """Per-plan refinement budget, counted in work so outcomes do not depend on machine load:
    sized so that a typical infeasible plan costs a few seconds. `seconds` is a safety cap."""

    seconds: float = 20.0
    # Halved from 60 and 4,000 once the opening check took the hopeless plans: on 20
    # seeds per set the planner then solves every problem in 120 s, where the double budget
    # misses two fridge-to-fridge problems (bench/planning_baseline.py compares both).
    # Measured again with the free hand and the hand precheck (c6b45c5, 40 seeds per
    # Fridges set): both solve all, the double budget 5% and 32% slower on the mean.
    attempts: int = 30  # candidate draws over the whole plan
    samples_per_action: int = 6  # candidate draws before an action gives up (backtracks)
    # The plan's first action has no action to backtrack to, so it draws until the plan's
    # draws are out (None); with `samples_per_action` there too, a plan whose first action
    # needed more than 6 draws failed with most of its 30 unspent: a feasible plan refined
    # again then succeeded in 70-95% of fresh tries (docs/datasets.md). An int is that
    # many draws (6: the refiner before 2026-12-25).
    first_action_draws: int | None = None
    motion_checks: int = 2000  # validity checks per OMPL query


class OutOfBudget(Exception):
    """The plan's draws or its time cap ran out."""
