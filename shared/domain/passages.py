"""Which doors, when shut, close the part of a space's front that a goal item passes.

An item goes into a space at the space's floor, and comes out of one where it stands; in
both it crosses the front within a band of heights: from its bottom to its top, plus the
little the hand may lift it (`RISE`). A door whose panel, shut, covers the front across that
band (and overlaps it sideways) is one the plan may have to open. Whether it must depends
on how far it already stands open and on its neighbours: that is for the model to learn;
this relation only says which doors are in the item's way at all, which neither the door's
pose nor its image tells (a three-door fridge's upper door is no obstacle to an item on
the lowest shelf).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from shared.assets import ITEMS
from shared.domain.relations import locate
from shared.schemas import Pose, Problem, Region, RegionKind
from shared.schemas.geometry import Box
from shared.schemas.scene import Body

RISE = 0.08  # metres the hand may lift an item above where it stands as it crosses a front
MIN_OVERLAP = 0.01  # metres of sideways overlap for a panel to count as covering


@dataclass(frozen=True)
class Span:
    """An interval (lo, hi) along one axis of a body's frame."""

    lo: float
    hi: float

    def overlap(self, other: Span) -> float:
        return min(self.hi, other.hi) - max(self.lo, other.lo)


def _across(pose: Pose, half: tuple[float, float, float]) -> Span:
    """The sideways (body y) extent of a box at `pose` in the body's frame."""
    c, s = abs(math.cos(pose.yaw)), abs(math.sin(pose.yaw))
    reach = s * half[0] + c * half[1]
    return Span(pose.y - reach, pose.y + reach)


def covering_doors(body: Body, region: Region, band: Span) -> list[str]:
    """The doors of `body` whose shut panels cover `region`'s front within heights `band`
    (in the body's frame)."""
    front = _across(region.box_pose, region.half_extents)
    out = []
    for door in body.doors:
        panel = door.shapes[0] if door.shapes else None
        if not isinstance(panel, Box):
            continue
        pose = door.joint.origin.compose(panel.pose)
        height = Span(pose.z - panel.half_extents[2], pose.z + panel.half_extents[2])
        if height.overlap(band) > 0 and _across(pose, panel.half_extents).overlap(front) > (
            MIN_OVERLAP
        ):
            out.append(f"{body.name}::{door.name}")
    return out


def shut_passages(problem: Problem) -> list[tuple[str, str]]:
    """(door, space) pairs: for each goal `In(item, space)`, the doors that cover the goal
    space's front where the item goes in, and those that cover the front of the space the
    item stands in now, where it comes out. In the order the goal and the scene give."""
    scene = problem.scene
    pairs: list[tuple[str, str]] = []
    for literal in problem.goal:
        if literal.predicate != "In" or len(literal.args) != 2:
            continue
        item, target = literal.args
        try:
            body = scene.body(item)
            goal_region = scene.region(target)
        except KeyError:
            continue
        height = ITEMS[body.asset.id].height(body.asset.params) if body.asset else 0.0
        ways = [(goal_region, None)]
        source = locate(scene, item)
        if source is not None:
            ways.insert(0, (source, body.pose.z))
        for region, z in ways:
            if region.kind != RegionKind.SPACE:
                continue
            owner = scene.body(region.body)
            floor = region.box_pose.z - region.half_extents[2]
            bottom = floor if z is None else z - owner.pose.z
            band = Span(bottom, bottom + height + RISE)
            for door in covering_doors(owner, region, band):
                if (door, region.name) not in pairs:
                    pairs.append((door, region.name))
    return pairs
