"""Solutions: a refined task plan with its bound values and trajectories, and the
statistics of the planner run that found it. The validator replays these."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, computed_field

from shared.schemas.outcome import AttemptPass, AttemptStatus, Sampler, describe
from shared.schemas.plan import TaskPlan
from shared.schemas.problem import Problem
from shared.schemas.version import SCHEMA_VERSION

BaseConf = tuple[float, float, float]
ArmConf = tuple[float, ...]

# The largest step between consecutive waypoints of a segment: what a replay may
# interpolate over without checking (the validator refuses larger steps; the refiner
# produces no larger ones). An arm joint moves at most MAX_ARM_STEP (rad; metres for the
# torso lift), the base at most MAX_BASE_STEP (m) and MAX_BASE_TURN (rad), a door at most
# MAX_DOOR_STEP (rad).
MAX_ARM_STEP = 0.05
MAX_BASE_STEP = 0.05
MAX_BASE_TURN = 0.1
MAX_DOOR_STEP = 0.06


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
    """One task plan the planner tried to refine, in order, and how it ended: a value
    (status, failed action, sampler, colliding parts), with its sentence rendered once."""

    plan: str
    score: float
    status: AttemptStatus
    seconds: float
    attempts: int = 0  # candidate draws the refinement made
    failed_action: int | None = None  # index into the plan's actions
    failed_text: str | None = None  # that action, e.g. pick(can1)
    sampler: Sampler | None = None
    colliding: list[str] = []  # most often seen colliding parts, most frequent first
    violation: str | None = None  # the validator's verdict on an `invalid` refinement
    tried_in: AttemptPass = AttemptPass.FIRST  # which of the planner's passes tried it

    @property
    def success(self) -> bool:
        return self.status == AttemptStatus.SUCCESS

    @computed_field
    @property
    def reason(self) -> str:
        return describe(
            self.status,
            self.failed_text,
            self.failed_action,
            self.sampler,
            self.colliding,
            self.violation,
        )


class Statistics(BaseModel):
    task_planning_seconds: float = 0.0
    scoring_seconds: float = 0.0  # the planner waiting for its scorer
    # the scorer's preparation (images, encoding) run beside K*: only what the planner
    # waited for of it is in scoring_seconds
    scoring_preparation_seconds: float = 0.0
    refinement_seconds: float = 0.0
    total_seconds: float = 0.0
    plans_considered: int = 0
    candidates: list[str] = []  # every distinct task plan the task planner gave, in order
    attempts: list[PlanAttempt] = []
    validation_seconds: float = 0.0  # replaying refined plans in the validator
    infeasible_refined: int = 0  # plans refined and failed before the solution (false positives)
    prechecked: int = 0  # of those, refused by a precheck (opening, cover) before any sampling
    demoted: int = 0  # plans set aside as they would meet a failure again (`demote`)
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
