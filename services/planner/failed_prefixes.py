"""What a failed refinement says about the plans not yet tried.

A refinement that fails at action i failed on the first i + 1 actions: the same actions
from the same initial state. Every other candidate that starts with those actions meets
the same geometry at the same step (the same door that will not swing, the same item out
of reach), so the planner refines it later, after the plans that do not share a failed
start. Measured on the clean Fridges datasets: of the candidates that
extend a prefix some other plan failed on, 0.6% (fridge-to-fridge) and 5% (table-to-fridge)
refine (docs/architecture.md). Demoted, never dropped: the planner stays complete.
"""

from __future__ import annotations

from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptStatus
from shared.schemas.plan import Action

# Outcomes that name the action the samplers gave up on. An `invalid` refinement reached
# the end, so it says nothing about a prefix.
_EVIDENCE = frozenset({AttemptStatus.FAILURE, AttemptStatus.TIMEOUT, AttemptStatus.PRECHECK})


class FailedPrefixes:
    """The plan prefixes refinement has failed on, in one problem."""

    def __init__(self) -> None:
        self._prefixes: set[tuple[Action, ...]] = set()

    def __len__(self) -> int:
        return len(self._prefixes)

    def record(self, task_plan: TaskPlan, status: AttemptStatus, failed_action: int | None) -> None:
        if status in _EVIDENCE and failed_action is not None:
            self._prefixes.add(task_plan.actions[: failed_action + 1])

    def extends_one(self, task_plan: TaskPlan) -> bool:
        """Whether the plan starts with a prefix that has failed (the plan itself included)."""
        actions = task_plan.actions
        return any(actions[:n] in self._prefixes for n in range(1, len(actions) + 1))
