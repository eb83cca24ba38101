"""Versioned, JSON round-trippable pydantic schemas."""

from shared.schemas.geometry import AABB, Box, Capsule, Cylinder, Pose, Shape, Sphere
from shared.schemas.literals import Literal, Value, ValueKind
from shared.schemas.plan import Action, ActionName, TaskPlan
from shared.schemas.problem import Problem
from shared.schemas.scene import (
    AssetRef,
    Body,
    Category,
    Joint,
    Link,
    Region,
    RegionKind,
    RobotConfig,
    Scene,
)
from shared.schemas.version import SCHEMA_VERSION

__all__ = [
    "AABB",
    "SCHEMA_VERSION",
    "Action",
    "ActionName",
    "AssetRef",
    "Body",
    "Box",
    "Capsule",
    "Category",
    "Cylinder",
    "Joint",
    "Link",
    "Literal",
    "Pose",
    "Problem",
    "Region",
    "RegionKind",
    "RobotConfig",
    "Scene",
    "Shape",
    "Sphere",
    "TaskPlan",
    "Value",
    "ValueKind",
]
