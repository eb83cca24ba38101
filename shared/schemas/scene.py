"""The Scene: everything needed to rebuild a world, as plain data.

A scene is self-contained: bodies carry their resolved primitive geometry, so the World
builder needs no asset library, and the asset id and parameters are kept alongside for
the learner (and for leave-one-asset-out experiments).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from shared.schemas.geometry import AABB, Angle, Coordinate, Frozen, LocalPose, Pose, Shape, Unit
from shared.schemas.limits import (
    MAX_ARM_JOINTS,
    MAX_BODIES,
    MAX_LINKS,
    MAX_NAME,
    MAX_PARAM,
    MAX_PARAMS,
    MAX_PART_SHAPES,
    MAX_REF,
    MAX_REGIONS,
    MAX_SCENE_SHAPES,
    MAX_SIZE,
)
from shared.schemas.version import SCHEMA_VERSION

Rgba = tuple[Unit, Unit, Unit, Unit]
Name = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=MAX_NAME)]
ParamValue = (
    Annotated[float, Field(ge=-MAX_PARAM, le=MAX_PARAM)]
    | Annotated[int, Field(ge=-MAX_PARAM, le=MAX_PARAM)]
    | Annotated[str, Field(max_length=MAX_NAME)]
    | bool
)
AxisComponent = Annotated[float, Field(ge=-1.0, le=1.0)]
HalfExtent = Annotated[float, Field(ge=0.0, le=MAX_SIZE)]


class Category(StrEnum):
    FOOD = "food"
    TABLE = "table"
    FRIDGE = "fridge"
    # Kitchens: movables
    BOTTLE = "bottle"
    MEDICINE = "medicine"
    LID = "lid"
    STAPLER = "stapler"  # the unseen category: only in fridge-to-fridge-stapler
    # Kitchens: furniture and fixtures
    CABINET = "cabinet"
    COUNTER = "counter"
    SINK = "sink"
    POT = "pot"
    DISHWASHER = "dishwasher"
    OVEN = "oven"


class AssetRef(Frozen):
    """Which procedural asset a body was built from, and with what parameters."""

    id: str = Field(pattern=r"^[a-z]+-[0-9]{2}$", max_length=MAX_NAME)
    params: dict[Annotated[str, Field(max_length=MAX_NAME)], ParamValue] = Field(
        {}, max_length=MAX_PARAMS
    )


class Joint(Frozen):
    """How a link hangs off its parent. Revolute joints turn about `axis` through `origin`."""

    type: Literal["fixed", "revolute"]
    origin: LocalPose = Pose()
    axis: tuple[AxisComponent, AxisComponent, AxisComponent] = (0.0, 0.0, 1.0)
    lower: Angle = 0.0
    upper: Angle = 0.0
    position: Angle = 0.0

    @model_validator(mode="after")
    def _check_limits(self) -> Joint:
        if self.type == "revolute":
            if max(abs(a) for a in self.axis) < 1e-6:
                raise ValueError(f"joint axis {self.axis} must not be zero")
            if not (self.lower <= self.upper <= math.pi):
                raise ValueError(
                    f"joint limits [{self.lower}, {self.upper}] must be ordered, <= pi"
                )
            if not (self.lower - 1e-9 <= self.position <= self.upper + 1e-9):
                raise ValueError(
                    f"joint position {self.position} outside limits [{self.lower}, {self.upper}]"
                )
        return self


class Link(Frozen):
    """A child link of a body; `parent` names another link of the same body or None (base)."""

    name: Name
    parent: str | None = Field(None, max_length=MAX_NAME)
    joint: Joint
    # at least one: PyBullet cannot build a part of no shapes (and nothing could see it)
    shapes: list[Shape] = Field(min_length=1, max_length=MAX_PART_SHAPES)
    rgba: Rgba = (0.8, 0.8, 0.8, 1.0)
    is_door: bool = False


class Body(Frozen):
    name: Name
    category: Category
    asset: AssetRef
    pose: Pose  # in the world frame: within the scene's bounds
    movable: bool = False
    shapes: list[Shape] = Field(min_length=1, max_length=MAX_PART_SHAPES)
    rgba: Rgba = (0.8, 0.8, 0.8, 1.0)
    links: list[Link] = Field([], max_length=MAX_LINKS)

    @model_validator(mode="after")
    def _check_links(self) -> Body:
        seen: set[str] = set()
        for link in self.links:
            if link.parent is not None and link.parent not in seen:
                raise ValueError(
                    f"link {link.name!r} of {self.name!r}: parent {link.parent!r} must be an "
                    "earlier link"
                )
            if link.name in seen:
                raise ValueError(f"duplicate link {link.name!r} in body {self.name!r}")
            seen.add(link.name)
        return self

    @property
    def doors(self) -> list[Link]:
        return [link for link in self.links if link.is_door]

    def shape_count(self) -> int:
        return len(self.shapes) + sum(len(link.shapes) for link in self.links)


class RegionKind(StrEnum):
    SURFACE = "surface"
    SPACE = "space"


class Region(Frozen):
    """A place objects can be put: the top of a surface or the inside of a storage space.

    `box` is given in the frame of `body`; for a surface, its top face is where objects rest.
    """

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*(::[a-z][a-z0-9_]*)?$", max_length=MAX_REF)
    kind: RegionKind
    body: str = Field(max_length=MAX_NAME)
    box_pose: LocalPose
    half_extents: tuple[HalfExtent, HalfExtent, HalfExtent]


class RobotConfig(Frozen):
    """The robot's base configuration (x, y, yaw) and arm joint positions."""

    base: tuple[Coordinate, Coordinate, Angle]
    arm: list[Angle] = Field([], max_length=MAX_ARM_JOINTS)


class Scene(Frozen):
    schema_version: int = SCHEMA_VERSION
    bounds: AABB
    bodies: list[Body] = Field(max_length=MAX_BODIES)
    regions: list[Region] = Field(max_length=MAX_REGIONS)
    robot: RobotConfig

    @field_validator("bodies")
    @classmethod
    def _check_shape_total(cls, bodies: list[Body]) -> list[Body]:
        total = sum(b.shape_count() for b in bodies)
        if total > MAX_SCENE_SHAPES:
            raise ValueError(f"{total} shapes in all, over MAX_SCENE_SHAPES={MAX_SCENE_SHAPES}")
        return bodies

    @model_validator(mode="after")
    def _check_within_bounds(self) -> Scene:
        """World-frame positions (bodies, the robot's base) lie within the scene's bounds."""
        lower, upper = self.bounds.lower, self.bounds.upper
        for i, body in enumerate(self.bodies):
            for axis, value, lo, hi in zip("xyz", body.pose.position, lower, upper, strict=True):
                if not lo <= value <= hi:
                    raise ValueError(
                        f"bodies.{i}.pose.{axis} ({body.name}): {value} is outside the "
                        f"scene's bounds [{lo}, {hi}]"
                    )
        for axis, value, lo, hi in zip(
            "xy", self.robot.base[:2], lower[:2], upper[:2], strict=True
        ):
            if not lo <= value <= hi:
                raise ValueError(
                    f"robot.base {axis}: {value} is outside the scene's bounds [{lo}, {hi}]"
                )
        return self

    @model_validator(mode="after")
    def _check_names(self) -> Scene:
        names = [b.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise ValueError("body names must be unique")
        bodies = set(names)
        for region in self.regions:
            if region.body not in bodies:
                raise ValueError(f"region {region.name!r} refers to unknown body {region.body!r}")
        return self

    def body(self, name: str) -> Body:
        for body in self.bodies:
            if body.name == name:
                return body
        raise KeyError(f"no body named {name!r}")

    def region(self, name: str) -> Region:
        for region in self.regions:
            if region.name == name:
                return region
        raise KeyError(f"no region named {name!r}")

    def object_names(self) -> set[str]:
        """What a plan may name: bodies, regions and doors."""
        names = {b.name for b in self.bodies} | {r.name for r in self.regions}
        return names | set(self.door_names())

    def shape_count(self) -> int:
        return sum(body.shape_count() for body in self.bodies)

    def door_names(self) -> list[str]:
        """Planning names of every door, `body::link`."""
        return [f"{b.name}::{d.name}" for b in self.bodies for d in b.doors]

    def movable_names(self) -> list[str]:
        return [b.name for b in self.bodies if b.movable]
