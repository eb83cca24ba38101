"""A planning problem: a scene, goal literals, and where it came from."""

from __future__ import annotations

from pydantic import Field, model_validator

from shared.schemas.geometry import Frozen
from shared.schemas.limits import MAX_GOAL, MAX_NAME, MAX_SEED
from shared.schemas.literals import Literal
from shared.schemas.scene import RegionKind, Scene
from shared.schemas.version import SCHEMA_VERSION

GOAL_REGION_KIND = {"In": RegionKind.SPACE, "On": RegionKind.SURFACE}


class Problem(Frozen):
    schema_version: int = SCHEMA_VERSION
    problem_set: str = Field(max_length=MAX_NAME)
    seed: int = Field(ge=0, le=MAX_SEED)
    scene: Scene
    goal: list[Literal] = Field(min_length=1, max_length=MAX_GOAL)

    @model_validator(mode="after")
    def _check_goal(self) -> Problem:
        movables = set(self.scene.movable_names())
        regions = {r.name: r.kind for r in self.scene.regions}
        for i, literal in enumerate(self.goal):
            where = f"goal[{i}] {literal}"
            if literal.predicate not in GOAL_REGION_KIND:
                raise ValueError(f"{where}: predicate must be one of {sorted(GOAL_REGION_KIND)}")
            if len(literal.args) != 2 or not all(isinstance(a, str) for a in literal.args):
                raise ValueError(f"{where}: takes two object names")
            obj, region = literal.args
            if obj not in movables:
                raise ValueError(f"{where}: unknown movable object {obj!r}")
            if region not in regions:
                raise ValueError(f"{where}: unknown region {region!r}")
            if regions[region] != GOAL_REGION_KIND[literal.predicate]:
                raise ValueError(f"{where}: {region!r} is a {regions[region]}")
        return self
