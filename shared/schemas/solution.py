"""Solutions: a refined task plan with its bound values and trajectories, and the
statistics of the planner run that found it. The validator replays these."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from shared.schemas.plan import TaskPlan
from shared.schemas.problem import Problem
from shared.schemas.version import SCHEMA_VERSION

BaseConf = tuple[float, float, float]
ArmConf = tuple[float, ...]


class Segment(BaseModel):
    """One piece of motion, replayed waypoint by waypoint.

    `base` and `arm` each hold either one configuration (held still) or one per waypoint;
    `door_angles` likewise while a door moves. `held` names the item in the hand (it moves
    with the hand); `grasped_handle` names the door whose handle the hand holds.
    """

    model_config = ConfigDict(extra="forbid")

    kind: str  # base, arm, approach, retreat, pull
    action: int
    base: list[BaseConf]
    arm: list[ArmConf]
    held: str | None = None
    door: str | None = None
    door_angles: list[float] = []
    grasped_handle: str | None = None

    def __len__(self) -> int:
        return max(len(self.base), len(self.arm), len(self.door_angles))

    def waypoint(self, i: int) -> tuple[BaseConf, ArmConf, float | None]:
        def pick(values: list, index: int):
            return values[index] if len(values) > 1 else values[0]

        angle = pick(self.door_angles, i) if self.door_angles else None
        return pick(self.base, i), pick(self.arm, i), angle


class Binding(BaseModel):
    """The continuous values one action was bound to."""

    model_config = ConfigDict(extra="forbid")

    action: int
    text: str
    base: BaseConf
    grasp: str | None = None
    pose: tuple[float, float, float, float] | None = None  # where a placed item ended
    door_angle: float | None = None  # where a pulled door was left


class PlanAttempt(BaseModel):
    """One task plan the planner tried to refine, in order."""

    plan: str
    score: float
    outcome: str  # success, failure, timeout
    seconds: float
    reason: str


class Statistics(BaseModel):
    task_planning_seconds: float = 0.0
    scoring_seconds: float = 0.0
    refinement_seconds: float = 0.0
    total_seconds: float = 0.0
    plans_considered: int = 0
    candidates: list[str] = []  # every distinct task plan the task planner gave, in order
    attempts: list[PlanAttempt] = []
    infeasible_refined: int = 0  # plans refined and failed before the solution (false positives)
    success: bool = False
    scorer_unavailable: bool = False  # the scorer could not be reached: baseline order used


class Solution(BaseModel):
    schema_version: int = SCHEMA_VERSION
    problem: Problem
    planner: str
    plan: TaskPlan | None = None
    bindings: list[Binding] = []
    segments: list[Segment] = []
    statistics: Statistics = Statistics()
