"""A necessary condition checked before any sampling: the front of a storage space is not
shut by that fridge's own doors at the height an item goes through.

Whatever the refiner samples, an item taken out of a space, or put into one, passes
through the space's open front, carried nearly level (the hand tilts down at most a
little, so the pre-grasp is at most a few centimetres above the item). Before the search,
each pick from a space and each place into one is checked with that fridge's doors at
their most open for that step (a door the plan pulls earlier at its upper limit, any other
where it stands): at the item's height, and a little above, a probe thinner than any item
is tried in a row of columns across the front, each column running from just inside the
front to beyond the doors' swing near it. When no column is free at any of those heights,
no sample could pass, and the plan fails at once, naming the doors, instead of after
seconds of sampling.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from shared.assets import ITEMS
from shared.domain.relations import locate, region_frame, to_local
from shared.schemas import Action, ActionName, Pose, Region, RegionKind
from shared.schemas.outcome import Sampler
from shared.world import World
from shared.world.world import COLLISION_TOLERANCE

PROBE_RADIUS = 0.02  # the hand's thickness, and less than any item's half width
PROBE_HALF_SPAN = 0.09  # the level hand's half span across its line (less than the Panda's)
RISES = (0.0, 0.04, 0.08)  # metres above the item's centre the hand may bring it through
FAN = np.linspace(-0.3, 0.3, 7)  # rad: headings of the straight line around the outward axis
STEP = 0.02  # metres between probe poses
DEPTHS = np.arange(-PROBE_RADIUS, 0.12, STEP)  # a column across the front, outwards
PLACEMENTS = 12  # placements sampled for a place into a space


@dataclass(frozen=True)
class Shut:
    """The way is shut for action `action` (its index in the plan) by `parts`: the doors
    over a space's front (`Sampler.OPENING`), what covers an open-top space
    (`Sampler.COVER`, `covered.py`), or, for a pick, the item itself, which no grasp
    could hold (`Sampler.GRASP_WIDTH`, `fitting.py`)."""

    action: int
    parts: list[str]
    check: Sampler = Sampler.OPENING


@dataclass(frozen=True)
class Passage:
    """A pick from a region or a place into one, as the plan reaches it (before sampling)."""

    index: int  # the action's index in the plan
    item: str
    region: Region
    placing: bool
    pulled: frozenset[str]  # the doors the plan has pulled before it
    picked: frozenset[str]  # the items the plan has picked by then, this one included


def passages(world: World, actions: list[Action]) -> Iterator[Passage]:
    """Each place of a plan into a region, and each pick from one of an item where it
    stands in `world` (an item an earlier place moved is left out: where that place left
    it is not known before sampling), in the plan's order. The prechecks walk these."""
    scene = world.scene
    pulled: set[str] = set()
    picked: set[str] = set()
    moved: set[str] = set()
    for index, action in enumerate(actions):
        if action.name == ActionName.PULL:
            pulled.add(action.args[0])
            continue
        item = action.args[0]
        if action.name == ActionName.PICK:
            picked.add(item)
            if item in moved:
                continue
            region = locate(scene, item, world.pose(item))
        else:
            moved.add(item)
            region = scene.region(action.args[1])
        if region is not None:
            placing = action.name == ActionName.PLACE
            yield Passage(index, item, region, placing, frozenset(pulled), frozenset(picked))


def shut_opening(
    world: World,
    actions: list[Action],
    sample_placement: Callable[[str, str], tuple[float, float, float, float] | None],
    approach: float,
) -> Shut | None:
    """The first pick from or place into a space whose front the fridge's doors shut, or
    None. `sample_placement(item, region)` draws a placement (x, y, z, yaw) or None;
    `approach` is the length of the refiner's straight line into a space."""
    scene = world.scene
    for step in passages(world, actions):
        region, item = step.region, step.item
        if step.placing:
            placements = (sample_placement(item, region.name) for _ in range(PLACEMENTS))
            starts = [p[:3] for p in placements if p is not None]
        else:
            starts = [world.pose(item).position]
        if region.kind != RegionKind.SPACE or not starts:
            continue
        asset = scene.body(item).asset
        middle = ITEMS[asset.id].height(asset.params) / 2
        rows = [(x, y, z + middle + rise) for x, y, z in starts for rise in RISES]
        with world.saved():
            for door in step.pulled:
                body, _, link = door.partition("::")
                if body == region.body:
                    spec = next(d for d in scene.body(body).doors if d.name == link)
                    world.set_door(door, spec.joint.upper)
            doors = _shut_by(world, region, rows, approach)
        if doors:
            return Shut(step.index, doors)
    return None


def _shut_by(world: World, region: Region, starts, approach: float) -> list[str]:
    """The doors that block every way out for every start, or [] when one way is free.

    From an item near the front the hand's straight line (`approach` long, a fan of
    headings) ends outside: the probe is swept along those lines. From an item deeper
    inside, the arm motion to the line's start may cross the front anywhere: the probe is
    tried in columns across the whole front, just outside it."""
    scene = world.scene
    body = scene.body(region.body)
    doors = {world.link_indices[(body.name, d.name)]: f"{body.name}::{d.name}" for d in body.doors}
    if not doors:
        return []
    frame = region_frame(scene, region)
    hx, hy, _ = region.half_extents
    edge = max(hy - PROBE_HALF_SPAN, 0.0)
    c = world.client
    shape = c.createCollisionShape(
        c.GEOM_CAPSULE, radius=PROBE_RADIUS, height=2 * (PROBE_HALF_SPAN - PROBE_RADIUS)
    )
    probe = _Probe(
        c,
        c.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape),
        world.body_ids[body.name],
        doors,
    )
    seen: set[str] = set()
    try:
        for start in starts:
            local = to_local(frame, start)
            if hx - local[0] + PROBE_RADIUS < approach:
                ways = [
                    [
                        (local[0] + t * math.cos(turn), local[1] + t * math.sin(turn), turn)
                        for t in np.arange(0.0, approach + 1e-9, STEP)
                    ]
                    for turn in FAN
                ]
            else:
                ways = [
                    [(hx + depth, lateral, 0.0) for depth in DEPTHS]
                    for lateral in np.arange(-edge, edge + 1e-9, STEP)
                ]
            for way in ways:
                points = [(frame.compose(Pose(x=float(x), y=float(y))), turn) for x, y, turn in way]
                blocker = probe.first_door([(p.x, p.y, start[2], frame.yaw + t) for p, t in points])
                if blocker is None:
                    return []
                seen.add(blocker)
    finally:
        c.removeBody(probe.body)
    return sorted(seen)


@dataclass
class _Probe:
    """A level bar the width of the hand, tried against one fridge's doors."""

    client: object
    body: int
    fridge: int
    doors: dict[int, str]

    def first_door(self, poses) -> str | None:
        """The first door the bar meets at the poses (x, y, z, heading) in turn, or None."""
        c = self.client
        for x, y, z, heading in poses:
            across = c.getQuaternionFromEuler((math.pi / 2, 0.0, heading))  # axis across
            c.resetBasePositionAndOrientation(self.body, (x, y, z), across)
            for link, name in self.doors.items():
                points = c.getClosestPoints(self.body, self.fridge, 0.0, -1, link)
                if any(p[8] < -COLLISION_TOLERANCE for p in points):
                    return name
        return None
