"""Geometry value types shared by every schema: poses and primitive shapes.

Every number is finite and bounded (shared/schemas/limits.py): coordinates, sizes,
angles, and a shape's offset from the frame it is given in.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from shared.schemas.limits import MAX_ANGLE, MAX_COORDINATE, MAX_SIZE

Vec3 = tuple[float, float, float]
Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
Position = tuple[Coordinate, Coordinate, Coordinate]
Angle = Annotated[float, Field(ge=-MAX_ANGLE, le=MAX_ANGLE)]
Size = Annotated[float, Field(gt=0, le=MAX_SIZE)]
Unit = Annotated[float, Field(ge=0.0, le=1.0)]


class Frozen(BaseModel):
    """Base for immutable, strict schema objects (unknown fields are errors, floats finite)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Pose(Frozen):
    """A rigid pose: position plus yaw about +z (everything in our scenes stands upright)."""

    x: Coordinate = 0.0
    y: Coordinate = 0.0
    z: Coordinate = 0.0
    yaw: Angle = 0.0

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


def _near_its_frame(pose: Pose) -> Pose:
    if max(abs(pose.x), abs(pose.y), abs(pose.z)) > MAX_SIZE:
        raise ValueError(
            f"offset {pose.position} is more than MAX_SIZE={MAX_SIZE} m from its body's frame"
        )
    return pose


# A pose given in a body's (or link's) frame: a part of the body, within MAX_SIZE of it.
LocalPose = Annotated[Pose, AfterValidator(_near_its_frame)]


class Box(Frozen):
    kind: Literal["box"] = "box"
    half_extents: tuple[Size, Size, Size]
    pose: LocalPose = Pose()


class Cylinder(Frozen):
    """Axis along the local z of its pose."""

    kind: Literal["cylinder"] = "cylinder"
    radius: Size
    length: Size
    pose: LocalPose = Pose()


class Sphere(Frozen):
    kind: Literal["sphere"] = "sphere"
    radius: Size
    pose: LocalPose = Pose()


class Capsule(Frozen):
    """Axis along the local z of its pose; `length` excludes the two hemispherical caps."""

    kind: Literal["capsule"] = "capsule"
    radius: Size
    length: Size
    pose: LocalPose = Pose()


Shape = Annotated[Box | Cylinder | Sphere | Capsule, Field(discriminator="kind")]


class AABB(Frozen):
    """Axis-aligned box given by its lower and upper corners."""

    lower: Position
    upper: Position

    @model_validator(mode="after")
    def _check_order(self) -> AABB:
        if not all(lo < hi for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise ValueError(f"lower {self.lower} must be below upper {self.upper} on every axis")
        return self

    def contains(self, point: Vec3, margin: float = 0.0) -> bool:
        return all(
            lo - margin <= v <= hi + margin
            for lo, v, hi in zip(self.lower, point, self.upper, strict=True)
        )
