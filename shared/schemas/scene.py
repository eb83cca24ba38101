"""The Scene: everything needed to rebuild a world, as plain data.

A scene is self-contained: bodies carry their resolved primitive geometry, so the World
builder needs no asset library, and the asset id and parameters are kept alongside for
the learner (and for leave-one-asset-out experiments).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Literal

from pydantic import Field, model_validator

from shared.schemas.geometry import AABB, Frozen, Pose, Shape
from shared.schemas.version import SCHEMA_VERSION

Rgba = tuple[float, float, float, float]
ParamValue = float | int | str | bool


class Category(StrEnum):
    FOOD = "food"
    TABLE = "table"
    FRIDGE = "fridge"


class AssetRef(Frozen):
    """Which procedural asset a body was built from, and with what parameters."""

    id: str = Field(pattern=r"^[a-z]+-[0-9]{2}$")
    params: dict[str, ParamValue] = {}


class Joint(Frozen):
    """How a link hangs off its parent. Revolute joints turn about `axis` through `origin`."""

    type: Literal["fixed", "revolute"]
    origin: Pose = Pose()
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    position: float = 0.0

    @model_validator(mode="after")
    def _check_limits(self) -> Joint:
        if self.type == "revolute":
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

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    parent: str | None = None
    joint: Joint
    shapes: list[Shape]
    rgba: Rgba = (0.8, 0.8, 0.8, 1.0)
    is_door: bool = False


class Body(Frozen):
    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    category: Category
    asset: AssetRef
    pose: Pose
    movable: bool = False
    shapes: list[Shape]
    rgba: Rgba = (0.8, 0.8, 0.8, 1.0)
    links: list[Link] = []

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


class RegionKind(StrEnum):
    SURFACE = "surface"
    SPACE = "space"


class Region(Frozen):
    """A place objects can be put: the top of a surface or the inside of a storage space.

    `box` is given in the frame of `body`; for a surface, its top face is where objects rest.
    """

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*(::[a-z][a-z0-9_]*)?$")
    kind: RegionKind
    body: str
    box_pose: Pose
    half_extents: tuple[float, float, float]


class RobotConfig(Frozen):
    """The robot's base configuration (x, y, yaw) and arm joint positions."""

    base: tuple[float, float, float]
    arm: list[float] = []


class Scene(Frozen):
    schema_version: int = SCHEMA_VERSION
    bounds: AABB
    bodies: list[Body]
    regions: list[Region]
    robot: RobotConfig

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

    def door_names(self) -> list[str]:
        """Planning names of every door, `body::link`."""
        return [f"{b.name}::{d.name}" for b in self.bodies for d in b.doors]

    def movable_names(self) -> list[str]:
        return [b.name for b in self.bodies if b.movable]
