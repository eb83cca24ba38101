"""What the samplers of one plan's refinement share: the world, the generators, the
checks and the budget, in one value passed to each sampler."""

from __future__ import annotations

import hashlib
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from services.planner.refinement.budget import Budget, OutOfBudget
from services.planner.refinement.collision import Attachment, CollisionChecker
from services.planner.refinement.kinematics import ArmIK, joint_limits
from shared.schemas import Action, Problem, TaskPlan
from shared.schemas.outcome import Sampler
from shared.schemas.solution import Binding, Segment
from shared.world import World


@dataclass
class Step:
    """One action's candidate binding, its trajectory, and what the hand holds after it."""

    binding: Binding
    segments: list[Segment]
    held: Attachment | None


def plan_generators(plan: TaskPlan, seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The search's generator and the precheck's, from the whole skeleton and the seed only:
    a plan's refinement never depends on what was refined before it."""
    digest = hashlib.sha256(plan.skeleton.encode()).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, len(digest), 4)]
    return (
        np.random.default_rng([seed, 0, *words]),
        np.random.default_rng([seed, 1, *words]),
    )


@dataclass
class Context:
    problem: Problem
    world: World
    budget: Budget
    actions: tuple[Action, ...]
    rng: np.random.Generator  # every draw of the search
    check_rng: np.random.Generator  # the precheck's placements (the search's stream stays)
    ik: ArmIK
    checker: CollisionChecker
    lower: np.ndarray  # arm joint limits
    upper: np.ndarray
    deadline: float
    attempts: int = 0
    stop_at: int | None = None  # the search stops before a draw past this many (`Search`)
    failures: Counter[tuple[int, Sampler]] = field(default_factory=Counter)

    @classmethod
    def create(
        cls, problem: Problem, world: World, budget: Budget, plan: TaskPlan, seed: int
    ) -> Context:
        rng, check_rng = plan_generators(plan, seed)
        lower, upper = joint_limits(world)
        return cls(
            problem=problem,
            world=world,
            budget=budget,
            actions=plan.actions,
            rng=rng,
            check_rng=check_rng,
            ik=ArmIK(world, rng),
            checker=CollisionChecker(world),
            lower=lower,
            upper=upper,
            deadline=time.perf_counter() + budget.seconds,
        )

    @property
    def scene(self):
        return self.problem.scene

    def tick(self) -> None:
        """Count one candidate draw; raise OutOfBudget when the draws or the time are spent."""
        self.attempts += 1
        if time.perf_counter() > self.deadline or self.attempts > self.budget.attempts:
            raise OutOfBudget

    def fail(self, index: int, sampler: Sampler) -> None:
        self.failures[(index, sampler)] += 1
