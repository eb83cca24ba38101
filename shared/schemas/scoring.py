"""Wire schemas of the scorer service (`POST /v1/score`, `POST /v1/prepare`, `GET /v1/model`).

Shared so the planner can call the service without importing scorer internals.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from shared.schemas.limits import MAX_PLAN_TEXT, MAX_PLANS
from shared.schemas.problem import Problem

PlanText = Annotated[str, Field(max_length=MAX_PLAN_TEXT)]


class ScoreRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    problem: Problem
    # task plan skeletons, e.g. "pull(fridge1::door1) pick(tomato1) ..."; the scorer's
    # max_plans setting is lower
    plans: list[PlanText] = Field(max_length=MAX_PLANS)


class ScoreTimings(BaseModel):
    images_s: float  # obtaining crops (render in-process or fetch from the renderer)
    encode_s: float  # encoding each object's images once
    plans_s: float  # scoring every plan in one batch
    total_s: float
    prepared: bool = False  # images and encoding were made before this request (times: theirs)


class PrepareRequest(BaseModel):
    """Make a problem's images and object encodings now and keep them, so that scoring
    its plans later is the plans alone (the planner sends this as K* starts)."""

    model_config = ConfigDict(extra="forbid")

    problem: Problem


class PrepareResponse(BaseModel):
    model_id: str
    images_s: float
    encode_s: float
    cached: bool  # already prepared: nothing was made


class ScoreResponse(BaseModel):
    scores: list[float]  # one feasibility score in [0, 1] per plan, in request order
    model_id: str
    device: str
    timings: ScoreTimings


class CalibrationInfo(BaseModel):
    """What makes the network's logits feasibility odds: `sigmoid(scale * logit + bias)`,
    fitted on `plans` labelled plans of `problems` training problems."""

    scale: float
    bias: float
    problems: int
    plans: int


class ModelInfo(BaseModel):
    model_id: str
    device: str
    config: dict
    metrics: dict
    progress: dict = Field(default_factory=dict)
    calibration: CalibrationInfo | None = None  # none: the scores are the plain sigmoid
