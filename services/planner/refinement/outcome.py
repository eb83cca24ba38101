"""What refining one task plan gives: bound values and trajectories, or why not."""

from __future__ import annotations

from pydantic import BaseModel

from services.planner.refinement.opening import Shut
from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptPass, AttemptStatus, Sampler, describe
from shared.schemas.solution import Binding, PlanAttempt, Segment


class Refinement(BaseModel):
    plan: TaskPlan
    status: AttemptStatus
    seconds: float
    attempts: int
    bindings: list[Binding] = []
    segments: list[Segment] = []
    failed_action: int | None = None
    sampler: Sampler | None = None
    colliding: list[str] = []  # most often seen colliding parts, most frequent first

    @classmethod
    def precheck(cls, plan: TaskPlan, seconds: float, shut: Shut) -> Refinement:
        """A plan stopped before sampling: the parts in `shut` close the way."""
        return cls(
            plan=plan,
            status=AttemptStatus.PRECHECK,
            seconds=seconds,
            attempts=0,
            failed_action=shut.action,
            sampler=shut.check,
            colliding=shut.parts,
        )

    @property
    def success(self) -> bool:
        return self.status == AttemptStatus.SUCCESS

    @property
    def failed_text(self) -> str | None:
        if self.failed_action is None or self.failed_action >= len(self.plan.actions):
            return None
        return str(self.plan.actions[self.failed_action])

    def reason(self) -> str:
        return describe(
            self.status, self.failed_text, self.failed_action, self.sampler, self.colliding
        )

    def attempt(self, score: float, tried_in: AttemptPass = AttemptPass.FIRST) -> PlanAttempt:
        """The record of this refinement in a planner run's statistics, tried in the
        planner's pass `tried_in`."""
        return PlanAttempt(
            plan=self.plan.skeleton,
            score=score,
            tried_in=tried_in,
            status=self.status,
            seconds=self.seconds,
            attempts=self.attempts,
            failed_action=self.failed_action,
            failed_text=self.failed_text,
            sampler=self.sampler,
            colliding=self.colliding,
        )
