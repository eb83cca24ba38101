"""Typed results of refining a task plan: bound values and trajectories, or why not."""

from __future__ import annotations

from enum import StrEnum

from pydantic import BaseModel

from shared.schemas import TaskPlan
from shared.schemas.solution import Binding, Segment

SHUT = "opening"  # the sampler name of a plan stopped before sampling: doors shut the way


class Status(StrEnum):
    SUCCESS = "success"
    FAILURE = "failure"
    TIMEOUT = "timeout"


class Refinement(BaseModel):
    plan: TaskPlan
    status: Status
    seconds: float
    attempts: int
    bindings: list[Binding] = []
    segments: list[Segment] = []
    failed_action: int | None = None
    failed_sampler: str | None = None
    colliding: list[str] = []  # most often seen colliding parts, most frequent first

    @property
    def success(self) -> bool:
        return self.status == Status.SUCCESS

    def reason(self) -> str:
        if self.success:
            return "refined"
        where = (
            f"action {self.failed_action} ({self.plan.actions[self.failed_action]})"
            if (self.failed_action is not None)
            else "plan"
        )
        if self.failed_sampler == SHUT:
            return f"{self.status}: {where}: the way through the front is shut by " + ", ".join(
                self.colliding
            )
        hits = f"; collisions with {', '.join(self.colliding)}" if self.colliding else ""
        return f"{self.status}: {where}: {self.failed_sampler} ran out{hits}"
