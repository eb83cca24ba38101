"""Which items, where they stand, offer no grasp the hand can carry through a front.

The grasp sampler (`services/planner/refinement/grasp.py`) holds an item that goes into a
storage space through its front by nearly level side grasps, kept through the place: the
fingers close across the way the hand comes, from the room side (+x) over a table or a
counter, within SIDE_GRASP_SPREAD of straight on, or from an end of a long item within
END_ON_EXTRA more. A wide item lying across that way offers none. This module holds that
rule and its angles, so the sampler, the refiner's precheck and the symbolic layer (which
gives such an item the fact that it must be set down and taken again before it goes
through a front: `symbolic.init_facts`) read one rule.
"""

from __future__ import annotations

import math

from shared.assets import ITEMS
from shared.assets.items import MAX_GRASP_WIDTH, ItemAsset
from shared.domain.relations import locate
from shared.schemas import Category, Problem, RegionKind

SIDE_GRASP_SPREAD = 0.6  # rad around +x (from the room side) for items on tables
END_ON_EXTRA = 0.6  # rad further round that an end-on grasp of a long item may come from
END_ON_JITTER = 0.1  # rad an end-on grasp's heading is drawn around the item's axis
SPACE_GRASP_SPREAD = 0.25  # rad around a storage space's inward axis, for items inside


def turn(t: float, heading: float) -> float:
    """How far round (rad, 0 to pi) the direction `t` is from `heading`."""
    return abs(math.remainder(t - heading, 2 * math.pi))


def front_graspable(
    asset: ItemAsset,
    params: dict,
    yaw: float,
    heading: float,
    spread: float = SPACE_GRASP_SPREAD,
) -> bool:
    """Whether the grasp sampler can draw a grasp of an item standing at `yaw` inside a
    storage space entered along `heading`: a level side grasp within `spread` of straight
    in whose fingers span the item, or, for a long item, one from its nearer end within
    `spread` + END_ON_EXTRA of straight in (the draw's jitter included). With
    SIDE_GRASP_SPREAD and heading 0 it is exact for an item on a table or a counter held by
    side grasps alone: every draw the sampler makes fails for width where it says False."""
    across = heading + math.pi / 2 - yaw  # the fingers' closing direction, coming straight in
    if asset.narrowest_across(params, across - spread, across + spread) <= MAX_GRASP_WIDTH:
        return True
    nearer_end = min(turn(yaw + k * math.pi, heading) for k in (0, 1))
    return nearer_end - END_ON_JITTER <= spread + END_ON_EXTRA


def unfit_for_fronts(problem: Problem) -> set[str]:
    """The items on a surface that no side grasp could carry through a front from where
    they stand (the lid aside: it is held from above anyway)."""
    scene = problem.scene
    unfit = set()
    for name in scene.movable_names():
        body = scene.body(name)
        region = locate(scene, name)
        if body.category == Category.LID or region is None or region.kind != RegionKind.SURFACE:
            continue
        asset, params = ITEMS[body.asset.id], body.asset.params
        if not front_graspable(asset, params, body.pose.yaw, 0.0, SIDE_GRASP_SPREAD):
            unfit.add(name)
    return unfit
