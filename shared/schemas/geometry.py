"""Geometry value types shared by every schema: poses and primitive shapes."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

Vec3 = tuple[float, float, float]
PositiveFloat = Annotated[float, Field(gt=0)]


class Frozen(BaseModel):
    """Base for immutable, strict schema objects (unknown fields are errors)."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class Pose(Frozen):
    """A rigid pose: position plus yaw about +z (everything in our scenes stands upright)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    @property
    def position(self) -> Vec3:
        return (self.x, self.y, self.z)

    def compose(self, other: Pose) -> Pose:
        """The pose `other`, given in this pose's frame, expressed in the parent frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose(
            x=self.x + c * other.x - s * other.y,
            y=self.y + s * other.x + c * other.y,
            z=self.z + other.z,
            yaw=wrap_angle(self.yaw + other.yaw),
        )

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.x, self.y, self.z, self.yaw)


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class Box(Frozen):
    kind: Literal["box"] = "box"
    half_extents: tuple[PositiveFloat, PositiveFloat, PositiveFloat]
    pose: Pose = Pose()


class Cylinder(Frozen):
    """Axis along the local z of its pose."""

    kind: Literal["cylinder"] = "cylinder"
    radius: PositiveFloat
    length: PositiveFloat
    pose: Pose = Pose()


class Sphere(Frozen):
    kind: Literal["sphere"] = "sphere"
    radius: PositiveFloat
    pose: Pose = Pose()


class Capsule(Frozen):
    """Axis along the local z of its pose; `length` excludes the two hemispherical caps."""

    kind: Literal["capsule"] = "capsule"
    radius: PositiveFloat
    length: PositiveFloat
    pose: Pose = Pose()


Shape = Annotated[Box | Cylinder | Sphere | Capsule, Field(discriminator="kind")]


class AABB(Frozen):
    """Axis-aligned box given by its lower and upper corners."""

    lower: Vec3
    upper: Vec3

    def contains(self, point: Vec3, margin: float = 0.0) -> bool:
        return all(
            lo - margin <= v <= hi + margin
            for lo, v, hi in zip(self.lower, point, self.upper, strict=True)
        )
