"""A second necessary condition checked before any sampling: an open-top space (a sink's
basin, a pot's inside) is not covered over.

An item goes into such a space, and comes out of it, from above, through the plane of its
rim. Before the search, each pick from one and each place into one is checked: thin
vertical probes (`PROBE_RADIUS`, thinner than any item) stand in a grid over the space's
opening, from its rim to `SPAN` above it. Bodies the plan has picked up by then do not
count (a lid taken off earlier is gone from there), nor the item or the robot. When every
probe meets a body, nothing can pass, and the plan fails at once, naming what covers the
space (the lid on a pot; the space's own walls, which may stop the probes at its edge, are
not named), instead of after seconds of sampling. A pot's probes stand inside its round
opening. With one probe free the
check says nothing: the samplers decide.
"""

from __future__ import annotations

import math

import numpy as np

from services.planner.refinement.collision import boxes_meet, hull, link_boxes
from services.planner.refinement.grasp import open_top
from services.planner.refinement.opening import Shut, passages
from shared.domain.relations import region_frame
from shared.schemas import Action, Category, Pose, Region
from shared.schemas.outcome import Sampler
from shared.world import World
from shared.world.world import COLLISION_TOLERANCE

PROBE_RADIUS = 0.01  # metres; every item is more than twice as thick
SPAN = 0.06  # metres above the rim the probes reach: a lid's rim, knob and handles
STEP = 0.015  # metres between probes: a gap an item passes through holds one


def covered_opening(world: World, actions: list[Action]) -> Shut | None:
    """The first pick from or place into an open-top space that something covers, or None."""
    for step in passages(world, actions):
        if not open_top(world.scene, step.region):
            continue
        covers = _covering(world, step.region, step.picked | {step.item})
        if covers:
            return Shut(step.index, covers, Sampler.COVER)
    return None


def _covering(world: World, region: Region, ignored: set[str]) -> list[str]:
    """The bodies but the region's own that meet the probes over its opening when every
    probe meets one, else []."""
    scene = world.scene
    frame = region_frame(scene, region)
    hx, hy, hz = region.half_extents
    xs = np.arange(-hx + PROBE_RADIUS, hx - PROBE_RADIUS + 1e-9, STEP)
    ys = np.arange(-hy + PROBE_RADIUS, hy - PROBE_RADIUS + 1e-9, STEP)
    grid = [(float(x), float(y)) for x in xs for y in ys]
    if scene.body(region.body).category == Category.POT:
        # A pot's inside is the square round its inner circle: the opening is the circle.
        reach = min(hx, hy) - PROBE_RADIUS
        grid = [(x, y) for x, y in grid if math.hypot(x, y) <= reach]
    centres = [frame.compose(Pose(x=x, y=y, z=hz + SPAN / 2)) for x, y in grid]
    if not centres:
        return []
    column = (
        (
            min(p.x for p in centres) - PROBE_RADIUS,
            min(p.y for p in centres) - PROBE_RADIUS,
            centres[0].z - SPAN / 2,
        ),
        (
            max(p.x for p in centres) + PROBE_RADIUS,
            max(p.y for p in centres) + PROBE_RADIUS,
            centres[0].z + SPAN / 2,
        ),
    )
    c = world.client
    near = {
        name: body_id
        for name, body_id in world.body_ids.items()
        if name not in ignored and boxes_meet(hull(link_boxes(c, body_id)), column)
    }
    if not near:
        return []
    shape = c.createCollisionShape(c.GEOM_CAPSULE, radius=PROBE_RADIUS, height=SPAN)
    probe = c.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape)
    seen: set[str] = set()
    try:
        for centre in centres:
            c.resetBasePositionAndOrientation(probe, centre.position, (0.0, 0.0, 0.0, 1.0))
            hit = next(
                (
                    name
                    for name, body_id in near.items()
                    if any(
                        p[8] < -COLLISION_TOLERANCE for p in c.getClosestPoints(probe, body_id, 0.0)
                    )
                ),
                None,
            )
            if hit is None:
                return []
            seen.add(hit)
    finally:
        c.removeBody(probe)
    # The space's own walls may stop the probes at its edge; what covers it is the rest.
    return sorted(seen - {region.body})
