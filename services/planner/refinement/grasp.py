"""The grasp sampler: candidate grasps of an item from its shape and where it stands."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from services.planner.refinement.context import Context
from shared.assets import FOODS
from shared.assets.food import MAX_GRASP_WIDTH
from shared.domain.relations import locate
from shared.schemas import ActionName, RegionKind, Scene
from shared.schemas.outcome import Sampler
from shared.world.robot import PALM_DEPTH, PALM_HALF_THICKNESS

SIDE_GRASP_CLEARANCE = 0.03  # grip at least this high on an item
SIDE_GRASP_TILT = (0.0, 0.9)  # rad below horizontal
SIDE_GRASP_SPREAD = 0.6  # rad around +x (from the room side) for items on tables
END_ON_EXTRA = 0.6  # rad further round that an end-on grasp of a long item may come from
TOP_GRASP_PROBABILITY = 0.25  # side grasps are the ones that fit into fridges
SPACE_GRASP_SPREAD = 0.25  # rad around a storage space's inward axis, for items inside
SPACE_GRASP_TILT = (0.0, 0.35)  # rad below horizontal, under shelves and ceilings
GRASP_DRAWS = 4
# An item reaching further toward the hand than the palm's face (a long item taken
# end-on, a box across its diagonal) is gripped nearer its near end instead of at its
# middle, PALM_CLEARANCE off the palm, with at least MIN_FINGER_OVERLAP of it between the
# fingers.
PALM_CLEARANCE = 0.004
MIN_FINGER_OVERLAP = 0.015


@dataclass(frozen=True)
class Grasp:
    """A grasp of an item standing where it is: the hand comes in along `approach` with the
    fingers closing along `opening`, the grasp centre `height` above the item's origin and
    `back` from it horizontally toward the hand."""

    name: str
    approach: np.ndarray
    opening: np.ndarray
    height: float
    back: float = 0.0

    def centre(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """The grasp centre for an item whose origin is at (x, y, z)."""
        level = math.hypot(self.approach[0], self.approach[1])
        if level < 1e-9:
            return (x, y, z + self.height)
        ux, uy = self.approach[0] / level, self.approach[1] / level
        return (x - self.back * ux, y - self.back * uy, z + self.height)


def inward_heading(scene: Scene, region_name: str) -> float:
    """Direction to reach into a region: through a fridge's open front, or across a
    table from the room side (-x)."""
    region = scene.region(region_name)
    if region.kind == RegionKind.SPACE:
        return scene.body(region.body).pose.yaw + math.pi
    return 0.0


def placed_into_space(ctx: Context, obj: str, index: int) -> bool:
    """Whether the plan's next place of `obj` after action `index` is into a space."""
    for later in ctx.actions[index + 1 :]:
        if later.name == ActionName.PLACE and later.args[0] == obj:
            return ctx.scene.region(later.args[1]).kind == RegionKind.SPACE
    return False


def grasps(ctx: Context, body: str, index: int, into_space: bool = False) -> Iterator[Grasp]:
    """Candidate grasps.

    Top grasps come straight down; side grasps come from the robot's side, level or
    tilted down (a level hand low over a table puts the wrist into it; a tilted one
    still reaches in under a shelf). Inside a storage space the hand can only come in
    through the open front, nearly level: side grasps only, close to the inward axis.
    An item that the plan places into a space next is held the same way (the grasp is
    kept through the place), so its grasps are nearly level side grasps too."""
    rng = ctx.rng
    food = ctx.scene.body(body)
    asset, params = FOODS[food.asset.id], food.asset.params
    height = asset.height(params)
    pose = ctx.world.pose(body)
    region = locate(ctx.scene, body, pose)
    inside = region is not None and region.kind == RegionKind.SPACE
    heading = inward_heading(ctx.scene, region.name) if inside else 0.0
    spread = SPACE_GRASP_SPREAD if inside else SIDE_GRASP_SPREAD
    tilts = SPACE_GRASP_TILT if inside or into_space else SIDE_GRASP_TILT
    top = 0.0 if inside or into_space else TOP_GRASP_PROBABILITY

    def fits(opening_yaw: float) -> bool:
        return asset.width_across(params, opening_yaw - pose.yaw) <= MAX_GRASP_WIDTH

    def off(t: float) -> float:
        return abs(math.remainder(t - heading, 2 * math.pi))

    for _ in range(GRASP_DRAWS):
        if rng.random() < top:
            # Fingers close across the item's narrow side (any side of a round item).
            yaw = pose.yaw + math.pi / 2 + rng.uniform(-0.15, 0.15)
            yaw += math.pi * int(rng.integers(2))
            if not fits(yaw):
                yaw = rng.uniform(-math.pi, math.pi)
            yield Grasp(
                f"top-{yaw:.2f}",
                np.array([0.0, 0.0, -1.0]),
                np.array([math.cos(yaw), math.sin(yaw), 0.0]),
                max(height - 0.025, height / 2),
            )
            continue
        theta = heading + rng.uniform(-spread, spread)
        if not fits(theta + math.pi / 2):
            # A long item is taken end-on: come in along its long axis, from the end
            # nearer the usual heading, when that is not too far round.
            ends = (pose.yaw + k * math.pi + rng.uniform(-0.1, 0.1) for k in (0, 1))
            theta = min(ends, key=off)
            if off(theta) > spread + END_ON_EXTRA:
                ctx.fail(index, Sampler.GRASP_WIDTH)
                continue
        tilt = rng.uniform(*tilts)
        approach = np.array(
            [math.cos(theta) * math.cos(tilt), math.sin(theta) * math.cos(tilt), -math.sin(tilt)]
        )
        grip = max(rng.uniform(0.5, 1.0) * height - 0.01, SIDE_GRASP_CLEARANCE)
        # Keep the palm's face (its nearest point: the upper edge, when tilted) clear of
        # the item's near end.
        reach = asset.width_across(params, theta - pose.yaw) / 2
        palm = PALM_DEPTH * math.cos(tilt) - PALM_HALF_THICKNESS * math.sin(tilt)
        back = min(max(0.0, reach - palm + PALM_CLEARANCE), max(0.0, reach - MIN_FINGER_OVERLAP))
        yield Grasp(
            f"side-{theta:.2f}-tilt-{tilt:.2f}",
            approach,
            np.array([-math.sin(theta), math.cos(theta), 0.0]),
            grip,
            back,
        )
