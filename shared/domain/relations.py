"""Where things are: which region supports or contains a movable, from geometry alone."""

from __future__ import annotations

import math

from shared.schemas.geometry import Pose
from shared.schemas.scene import Category, Region, RegionKind, Scene

SURFACE_TOLERANCE = 0.01
LID_REST = 0.02  # a lid this close above a pot's rim rests on it


def to_local(frame: Pose, point: tuple[float, float, float]) -> tuple[float, float, float]:
    """A world point in the coordinates of `frame`."""
    dx, dy = point[0] - frame.x, point[1] - frame.y
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    return (c * dx + s * dy, -s * dx + c * dy, point[2] - frame.z)


def region_frame(scene: Scene, region: Region) -> Pose:
    """The world pose of a region's box centre."""
    return scene.body(region.body).pose.compose(region.box_pose)


def holds(scene: Scene, region: Region, position: tuple[float, float, float]) -> bool:
    """Whether an object whose base is at `position` rests in or on `region`."""
    local = to_local(region_frame(scene, region), position)
    hx, hy, hz = region.half_extents
    if abs(local[0]) > hx or abs(local[1]) > hy:
        return False
    if region.kind == RegionKind.SURFACE:
        return abs(local[2]) <= SURFACE_TOLERANCE
    return -hz - SURFACE_TOLERANCE <= local[2] <= hz


def locate(scene: Scene, movable: str, pose: Pose | None = None) -> Region | None:
    """The region holding `movable` (storage spaces win over the surfaces beneath them)."""
    position = (pose or scene.body(movable).pose).position
    found = [r for r in scene.regions if holds(scene, r, position)]
    found.sort(key=lambda r: r.kind != RegionKind.SPACE)
    return found[0] if found else None


def covered_space(scene: Scene, lid: str, pose: Pose | None = None) -> Region | None:
    """The pot's inside that a lid rests on (its bottom on the rim, over the inside), if any."""
    position = (pose or scene.body(lid).pose).position
    for region in scene.regions:
        if scene.body(region.body).category != Category.POT:
            continue
        local = to_local(region_frame(scene, region), position)
        hx, hy, hz = region.half_extents
        if abs(local[0]) <= hx and abs(local[1]) <= hy and 0.0 <= local[2] - hz <= LID_REST:
            return region
    return None
