"""Labelled plan-feasibility datasets: one record per problem (a JSON line).

A record holds the Problem, every candidate task plan with its label and how the label
was obtained, what refinement found for each attempted plan, and the solution found.
Images are not stored: the renderer recreates them deterministically from the scene.
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import BaseModel, ConfigDict

from shared.schemas.outcome import AttemptStatus
from shared.schemas.problem import Problem
from shared.schemas.version import SCHEMA_VERSION


class LabelSource(StrEnum):
    SOLUTION = "solution"  # the plan the planner refined: positive
    REFINEMENT_FAILED = "refinement-failed"  # attempted and failed: negative
    IRRELEVANT = "irrelevant-object"  # touches an object the goal does not need: negative
    UNATTEMPTED = "unattempted"  # never refined: unlabelled
    REFINED = "refined"  # refined on its own (--labels refined): label = its outcome


class Recheck(BaseModel):
    """One more refinement of a labelled plan on its own, by `pigi recheck`: a scorer ranked
    it among a problem's first plans, where a wrong negative costs the most."""

    model_config = ConfigDict(extra="forbid")

    name: str  # the pass: which scorer chose the plans, and the seed (`pigi recheck --name`)
    outcome: AttemptStatus
    seconds: float
    label_before: int | None
    source_before: LabelSource
    outcome_before: AttemptStatus | None = None


class LabelledPlan(BaseModel):
    model_config = ConfigDict(extra="forbid")

    plan: str  # skeleton text, e.g. "pull(fridge1::door1) pick(tomato1) place(...)"
    label: int | None  # 1 feasible, 0 infeasible, None unlabelled
    source: LabelSource
    paper_label: int | None = None  # the label the paper's procedure gives
    refinement_seconds: float | None = None
    # How its refinement ended (older datasets hold only success, failure or timeout).
    outcome: AttemptStatus | None = None
    reason: str | None = None  # why refinement failed, as a person reads it
    failed_action: int | None = None  # the action `reason` names (older datasets: None)
    colliding: list[str] = []  # the parts the failure blames (older datasets: in `reason`)
    rechecks: list[Recheck] = []  # later refinements of it on its own (`pigi recheck`)


class RecordStatus(StrEnum):
    SOLVED = "solved"
    UNSOLVED = "unsolved"  # every plan failed within the budgets
    CRASHED = "crashed"
    TIMEOUT = "timeout"


class ProblemRecord(BaseModel):
    model_config = ConfigDict(extra="forbid")

    schema_version: int = SCHEMA_VERSION
    problem_set: str
    seed: int
    labels: str  # "paper" or "refined"
    status: RecordStatus
    reason: str | None = None
    problem: Problem | None = None
    plans: list[LabelledPlan] = []
    solution: str | None = None  # the refined plan's skeleton
    seconds: float = 0.0
    code_version: str = ""
