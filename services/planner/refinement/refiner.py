"""Refining a task plan: bind each action's continuous values by sampling, with
backtracking, inside a per-plan budget of draws and time.

Each action has a sampler (pick, place, pull) that yields candidate bindings (base pose,
grasp, IK solution, approach and OMPL arm motion); a candidate is taken only when every
step is collision-free. When an action runs out of candidates the search backtracks to
the previous action and draws a new candidate there; the first action, with none before
it, draws until the plan's budget is out (`Budget.first_action_draws`). A plan's
refinement depends only on the problem, the skeleton and the seed
(`context.plan_generators`).
"""

from __future__ import annotations

import itertools
import time
from collections import Counter

from services.planner.refinement.arm import SPACE_APPROACH
from services.planner.refinement.budget import Budget, OutOfBudget
from services.planner.refinement.collision import Attachment
from services.planner.refinement.context import Context, Step
from services.planner.refinement.covered import covered_opening
from services.planner.refinement.fitting import unfitting_pick
from services.planner.refinement.hand_passage import blocked_hand
from services.planner.refinement.opening import shut_opening
from services.planner.refinement.outcome import Refinement
from services.planner.refinement.pick import pick
from services.planner.refinement.place import place, placement
from services.planner.refinement.pull import pull
from shared.schemas import Action, ActionName, Pose, Problem, TaskPlan
from shared.schemas.outcome import AttemptStatus
from shared.world import World
from shared.world.robot import TUCKED_ARM

__all__ = ["Budget", "Refiner"]


class Refiner:
    """Refines task plans of one problem in its own World. `precheck` runs the checks
    before sampling (the opening, the cover, the grasp fit and, where they pass, the hand;
    off: the paper's baseline, sampling alone)."""

    def __init__(
        self,
        problem: Problem,
        budget: Budget | None = None,
        seed: int = 0,
        precheck: bool = True,
    ) -> None:
        self.problem = problem
        self.budget = budget or Budget()
        self.seed = seed
        self.precheck = precheck
        self.world = World(problem.scene, visuals=False)

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Refiner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def refine(
        self, plan: TaskPlan, budget: Budget | None = None, seed: int | None = None
    ) -> Refinement:
        """Refine `plan` within `budget` (default: the refiner's) with draws from `seed`
        (default: the refiner's)."""
        ctx = Context.create(
            self.problem,
            self.world,
            budget or self.budget,
            plan,
            self.seed if seed is None else seed,
        )
        start = time.perf_counter()
        steps: list[Step] = []
        with self.world.saved():
            if self.precheck:
                actions = list(plan.actions)
                found = [
                    shut_opening(
                        self.world,
                        actions,
                        lambda obj, region: placement(
                            self.problem.scene, obj, region, ctx.check_rng
                        ),
                        SPACE_APPROACH,
                    ),
                    covered_opening(self.world, actions),
                    unfitting_pick(self.world, actions),
                ]
                shut = min(
                    (f for f in found if f is not None), key=lambda f: f.action, default=None
                )
                if shut is None:  # the costlier check, where the others pass the plan
                    shut = blocked_hand(ctx)
                if shut is not None:
                    return Refinement.precheck(plan, time.perf_counter() - start, shut)
            status = AttemptStatus.FAILURE
            try:
                if _search(ctx, 0, None, steps):
                    status = AttemptStatus.SUCCESS
            except OutOfBudget:
                status = AttemptStatus.TIMEOUT
        seconds = time.perf_counter() - start
        if status == AttemptStatus.SUCCESS:
            return Refinement(
                plan=plan,
                status=status,
                seconds=seconds,
                attempts=ctx.attempts,
                bindings=[s.binding for s in steps],
                segments=[seg for s in steps for seg in s.segments],
            )
        # Report the deepest action that failed, and the sampler that failed most there.
        deepest = max((a for a, _ in ctx.failures), default=0)
        at_deepest = [(n, s) for (a, s), n in ctx.failures.items() if a == deepest]
        return Refinement(
            plan=plan,
            status=status,
            seconds=seconds,
            attempts=ctx.attempts,
            failed_action=deepest,
            sampler=max(at_deepest)[1] if at_deepest else None,
            colliding=[name for name, _ in Counter(ctx.checker.seen).most_common(3)],
        )


def _search(ctx: Context, index: int, held: Attachment | None, steps: list[Step]) -> bool:
    if index == len(ctx.actions):
        return True
    action = ctx.actions[index]
    draws = ctx.budget.first_action_draws if index == 0 else ctx.budget.samples_per_action
    for _ in itertools.count() if draws is None else range(draws):
        ctx.tick()
        with ctx.world.saved():
            step = _sample(ctx, action, index, held)
            if step is None:
                continue
            _apply(ctx, step, action)
            steps.append(step)
            if _search(ctx, index + 1, step.held, steps):
                return True
            steps.pop()
    return False


def _sample(ctx: Context, action: Action, index: int, held: Attachment | None) -> Step | None:
    """One candidate binding for `action`; the world is left as it was found."""
    with ctx.world.saved():
        match action.name:
            case ActionName.PICK:
                return pick(ctx, action, index)
            case ActionName.PLACE:
                return place(ctx, action, index, held)
            case ActionName.PULL:
                return pull(ctx, action, index)
    return None


def _apply(ctx: Context, step: Step, action: Action) -> None:
    """Leave the world as the action leaves it (held items move with the hand later)."""
    b = step.binding
    world = ctx.world
    if action.name == ActionName.PLACE and b.pose is not None:
        x, y, z, yaw = b.pose
        world.set_pose(action.args[0], Pose(x=x, y=y, z=z, yaw=yaw))
    if action.name == ActionName.PULL and b.door_angle is not None:
        world.set_door(action.args[0], b.door_angle)
    world.robot.set_base(*b.base)
    world.robot.set_arm(TUCKED_ARM)
    if step.held is not None:
        ctx.checker.place_attached(step.held)
