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
from collections.abc import Generator

from services.planner.refinement.arm import SPACE_APPROACH
from services.planner.refinement.budget import Budget, OutOfBudget
from services.planner.refinement.collision import Attachment
from services.planner.refinement.context import Context, Step
from services.planner.refinement.covered import covered_opening
from services.planner.refinement.fitting import unfitting_pick
from services.planner.refinement.hand_passage import blocked_hand
from services.planner.refinement.opening import Shut, shut_opening
from services.planner.refinement.outcome import Refinement
from services.planner.refinement.pick import pick
from services.planner.refinement.place import place, placement
from services.planner.refinement.pull import pull
from shared.schemas import Action, ActionName, Pose, Problem, TaskPlan
from shared.schemas.outcome import AttemptStatus
from shared.world import World
from shared.world.robot import TUCKED_ARM

__all__ = ["Budget", "Refiner", "Search"]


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
        self._stopped: set[Search] = set()  # searches stopped between turns

    def close(self) -> None:
        for search in list(self._stopped):
            search.close()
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
        result = self.search(plan, budget, seed).run()
        assert result is not None  # a search run without a quota ends
        return result

    def search(
        self, plan: TaskPlan, budget: Budget | None = None, seed: int | None = None
    ) -> Search:
        """`plan`'s refinement as a search that can stop after some draws and go on later
        (`Search.run`), other plans refined in between."""
        ctx = Context.create(
            self.problem,
            self.world,
            budget or self.budget,
            plan,
            self.seed if seed is None else seed,
        )
        return Search(self, ctx, plan)


class Search:
    """One plan's refinement, run in turns: `run(draws)` goes on for at most that many
    more candidate draws, and returns the Refinement once it ends, or None when it stops
    with the plan's draws unspent. Between turns the refiner's World is as the search
    found it, so other plans can be refined in it; the next turn puts the world back where
    this search stood and goes on with the same generators, so a search run in turns
    makes exactly the draws, and ends exactly as, one run at once; once it has ended, the
    world is as a plain `refine` leaves it. A stopped search that will not be run again is
    `close`d."""

    def __init__(self, refiner: Refiner, ctx: Context, plan: TaskPlan) -> None:
        self.refiner = refiner
        self.ctx = ctx
        self.plan = plan
        self.seconds = 0.0  # time spent in its turns
        self.turns = 0
        self._steps: list[Step] = []
        self._run = self._refinement()
        self._stood: int | None = None  # where the search stopped (`World.snapshot`)
        self._left = ctx.budget.seconds  # of its time cap
        self.result: Refinement | None = None
        self._shut: Shut | None = None

    @property
    def draws(self) -> int:
        """Candidate draws made so far."""
        return self.ctx.attempts

    def run(self, draws: int | None = None) -> Refinement | None:
        """Go on until the refinement ends, or for at most `draws` more draws (None: no
        limit); the Refinement once it has ended, None when it stopped short."""
        if self.result is not None:
            return self.result
        world, ctx = self.refiner.world, self.ctx
        start = time.perf_counter()
        found = None if draws is None else world.snapshot()  # a turn with no quota ends
        ctx.deadline = start + self._left
        ctx.stop_at = None if draws is None else ctx.attempts + draws
        self.turns += 1
        self._back()
        try:
            next(self._run)
        except StopIteration as end:
            if found is not None:
                world.drop(found)
            self.seconds += time.perf_counter() - start
            self.result = self._outcome(end.value)
            return self.result
        assert found is not None
        self._stood = world.snapshot()
        self.refiner._stopped.add(self)
        world.back_to(found)
        world.drop(found)
        self.seconds += time.perf_counter() - start
        self._left = ctx.deadline - time.perf_counter()
        return None

    def close(self) -> None:
        """Give the search up where it stopped; the world is left as it is. The refiner
        closes the searches still stopped when it closes."""
        world = self.refiner.world
        found = world.snapshot()
        self._back()
        self._run.close()
        world.back_to(found)
        world.drop(found)

    def _back(self) -> None:
        """Put the world back where the search stopped (nothing the first time)."""
        self.refiner._stopped.discard(self)
        if self._stood is not None:
            self.refiner.world.back_to(self._stood)
            self.refiner.world.drop(self._stood)
            self._stood = None

    def _refinement(self) -> Generator[None, None, AttemptStatus]:
        """The search, stopping (a `yield`) before a draw past `ctx.stop_at`; its value
        is the status it ended with (PRECHECK: `self._shut` says why)."""
        refiner, ctx, plan = self.refiner, self.ctx, self.plan
        world = refiner.world
        with world.saved():
            if refiner.precheck:
                actions = list(plan.actions)
                found = [
                    shut_opening(
                        world,
                        actions,
                        lambda obj, region: placement(
                            refiner.problem.scene, obj, region, ctx.check_rng
                        ),
                        SPACE_APPROACH,
                    ),
                    covered_opening(world, actions),
                    unfitting_pick(world, actions),
                ]
                shut = min(
                    (f for f in found if f is not None), key=lambda f: f.action, default=None
                )
                if shut is None:  # the costlier check, where the others pass the plan
                    shut = blocked_hand(ctx)
                if shut is not None:
                    self._shut = shut
                    return AttemptStatus.PRECHECK
            try:
                if (yield from _search(ctx, 0, None, self._steps)):
                    return AttemptStatus.SUCCESS
            except OutOfBudget:
                return AttemptStatus.TIMEOUT
        return AttemptStatus.FAILURE

    def report(self) -> Refinement:
        """A stopped search as it stands (`AttemptStatus.STOPPED`): its draws and seconds so
        far, and where its draws failed, as a failed refinement reports it (no failure
        yet: no action named)."""
        if self.result is not None:
            return self.result
        report = self._outcome(AttemptStatus.STOPPED)
        if not self.ctx.failures:
            report.failed_action = None
        return report

    def _outcome(self, status: AttemptStatus) -> Refinement:
        ctx, plan, seconds = self.ctx, self.plan, self.seconds
        if status == AttemptStatus.PRECHECK:
            assert self._shut is not None
            return Refinement.precheck(plan, seconds, self._shut)
        if status == AttemptStatus.SUCCESS:
            return Refinement(
                plan=plan,
                status=status,
                seconds=seconds,
                attempts=ctx.attempts,
                bindings=[s.binding for s in self._steps],
                segments=[seg for s in self._steps for seg in s.segments],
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


def _search(
    ctx: Context, index: int, held: Attachment | None, steps: list[Step]
) -> Generator[None, None, bool]:
    """Bind actions `index` on, depth first; stops (yields) before any draw past
    `ctx.stop_at`, with the world where this level stands."""
    if index == len(ctx.actions):
        return True
    action = ctx.actions[index]
    draws = ctx.budget.first_action_draws if index == 0 else ctx.budget.samples_per_action
    for _ in itertools.count() if draws is None else range(draws):
        while ctx.stop_at is not None and ctx.attempts >= ctx.stop_at:
            yield
        ctx.tick()
        with ctx.world.saved():
            step = _sample(ctx, action, index, held)
            if step is None:
                continue
            _apply(ctx, step, action)
            steps.append(step)
            if (yield from _search(ctx, index + 1, step.held, steps)):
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
