"""The bounds every reader of a schema enforces, so the services and the CLI agree.

Numbers: every float in a schema is finite (the models are built with
`allow_inf_nan=False`), and geometry has physical bounds: positions within
`MAX_COORDINATE` of the origin (a body's pose and the robot's base within the scene's own
bounds besides), sizes and a part's offset from its body's frame at most `MAX_SIZE`,
angles within `MAX_ANGLE`. Seeds are 64-bit. Lists and names have hard caps (`MAX_*`);
the scorer and the renderer refuse scenes over their own, lower, per-request limits
(`max_objects`, `max_shapes`: `scene_over_limit`, defaults below).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from shared.schemas.scene import Scene

MAX_COORDINATE = 100.0  # m: any position, and the scene's bounds
MAX_SIZE = 5.0  # m: a half extent, radius or length; a shape's or link's offset in its body
MAX_ANGLE = 4 * math.pi  # rad: any yaw, joint angle or limit (two turns either way)
MAX_PARAM = 1e6  # an asset parameter's magnitude
MAX_SEED = 2**63 - 1

MAX_NAME = 64  # characters of a body, link, region or value name
MAX_REF = 2 * MAX_NAME + 2  # a reference to one: `fridge1::door1`, `@food`
MAX_BODIES = 256
MAX_REGIONS = 256
MAX_LINKS = 32  # per body (doors and shelves)
MAX_PART_SHAPES = 256  # per body base or link
MAX_SCENE_SHAPES = 4096
MAX_PARAMS = 64  # asset parameters per body
MAX_ARM_JOINTS = 16
MAX_GOAL = 16  # goal literals
MAX_ARGS = 8  # arguments of a literal
MAX_PLAN_ACTIONS = 64
MAX_PLAN_TEXT = 4096  # characters of a plan skeleton
MAX_PLANS = 4096  # plans in one score request
MAX_K = 100_000  # top-k task plans a job may ask for (the planner API's max_k is lower)
MAX_ATTEMPTS = 1_000_000  # refinement draws per task plan
MAX_JOB_SECONDS = 86_400.0  # a job's cap and a plan's refinement time
MAX_RETRIES = 10  # more attempts of a job whose worker died

# Per-request limits of the scorer and the renderer (settings `max_objects`, `max_shapes`):
# objects are bodies, regions and doors (what a plan may name), shapes every primitive.
DEFAULT_MAX_OBJECTS = 128
DEFAULT_MAX_SHAPES = 1024


@dataclass(frozen=True)
class OverLimit:
    """A scene over a service's limit: which setting, the scene's count and the limit."""

    setting: str
    what: str
    count: int
    limit: int

    def __str__(self) -> str:
        return f"{self.what} {self.count} exceeds the limit {self.setting}={self.limit}"


def scene_over_limit(scene: Scene, max_objects: int, max_shapes: int) -> OverLimit | None:
    """The first of the scene's counts over its limit, or None if within both."""
    objects = len(scene.object_names())
    if objects > max_objects:
        return OverLimit("max_objects", "number of objects", objects, max_objects)
    shapes = scene.shape_count()
    if shapes > max_shapes:
        return OverLimit("max_shapes", "number of shapes", shapes, max_shapes)
    return None
