"""Typed results of refining a task plan: bound values and trajectories, or why not."""

from __future__ import annotations

from enum import StrEnum

from pydantic import BaseModel

from shared.schemas import TaskPlan


class Status(StrEnum):
    SUCCESS = "success"
    FAILURE = "failure"
    TIMEOUT = "timeout"


class Segment(BaseModel):
    """One piece of motion. `arm` waypoints are 7-D; base waypoints are (x, y, yaw);
    `door` holds the door angle per waypoint while pulling; `held` names the item in hand."""

    kind: str  # base, arm, approach, retreat, pull
    action: int
    base: list[tuple[float, float, float]]
    arm: list[tuple[float, ...]]
    held: str | None = None
    door: str | None = None
    door_angles: list[float] = []
    grasped_handle: str | None = None


class Binding(BaseModel):
    """The continuous values one action was bound to."""

    action: int
    text: str
    base: tuple[float, float, float]
    grasp: str | None = None  # grasp name, e.g. "top-0" or "side-3"
    pose: tuple[float, float, float, float] | None = None  # placement (x, y, z, yaw)
    door_angle: float | None = None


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
        hits = f"; collisions with {', '.join(self.colliding)}" if self.colliding else ""
        return f"{self.status}: {where}: {self.failed_sampler} ran out{hits}"
