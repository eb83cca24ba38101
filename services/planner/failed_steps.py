"""What a failed refinement says about the plans not yet tried.

A refinement that fails at action i failed to take that action from the symbolic state the
actions before it reach. Every other candidate that takes the same action from the same
symbolic state meets the same geometry there (the same door that will not swing, the same
item out of reach), however it got there: the same actions, or the same pulls in another
order. The planner refines such plans later, after the plans that reach no failed step.
Demoted, never dropped: the planner stays complete.

Measured on the clean Fridges datasets in length order (`bench/failed_steps.py`): a failed
step covers about three times as many candidates as the identical prefix alone (the rule
before it), and few of them refine (docs/architecture.md).
"""

from __future__ import annotations

from collections import Counter

from shared.domain.symbolic import State, Task
from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptStatus
from shared.schemas.plan import Action

# Outcomes that name the action the samplers gave up on. An `invalid` refinement reached
# the end, so it says nothing about a step.
_EVIDENCE = frozenset({AttemptStatus.FAILURE, AttemptStatus.TIMEOUT, AttemptStatus.PRECHECK})

Step = tuple[State, Action] | tuple[Action, ...]


class FailedSteps:
    """The steps (a symbolic state and the action taken from it) refinement has failed at,
    in one problem. Without a `task`, or for a plan the task cannot run, a step is the
    plan's prefix up to the action: the same actions from the same initial state."""

    def __init__(self, task: Task | None = None) -> None:
        self._task = task
        self._failed: Counter[Step] = Counter()
        self._steps_of: dict[str, list[Step]] = {}  # by skeleton: a plan is asked about often

    def __len__(self) -> int:
        return len(self._failed)

    def record(self, task_plan: TaskPlan, status: AttemptStatus, failed_action: int | None) -> None:
        if status in _EVIDENCE and failed_action is not None:
            self._failed[self._steps(task_plan)[failed_action]] += 1

    def covers(self, task_plan: TaskPlan) -> bool:
        """Whether the plan takes a step that has failed (the plan itself included)."""
        return self.failures(task_plan) > 0

    def failures(self, task_plan: TaskPlan) -> int:
        """How often the most-failed step the plan takes has failed: among demoted plans,
        one whose step failed once goes before one whose step failed twice (refinement
        samples, so a step can fail once and still be feasible)."""
        return max((self._failed[step] for step in self._steps(task_plan)), default=0)

    def _steps(self, task_plan: TaskPlan) -> list[Step]:
        key = task_plan.skeleton
        if key not in self._steps_of:
            self._steps_of[key] = self._run(task_plan)
        return self._steps_of[key]

    def _run(self, task_plan: TaskPlan) -> list[Step]:
        actions = task_plan.actions
        if self._task is not None:
            try:
                states = self._task.run(task_plan)
            except ValueError:
                pass
            else:
                return list(zip(states, actions, strict=False))
        return [actions[: i + 1] for i in range(len(actions))]
