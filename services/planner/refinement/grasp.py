"""The grasp sampler: candidate grasps of an item from its shape and where it stands."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from services.planner.refinement.context import Context
from shared.assets import ITEMS
from shared.assets.food import MAX_GRASP_WIDTH
from shared.assets.items import ItemAsset
from shared.domain.grasp_fit import (
    END_ON_EXTRA,
    END_ON_JITTER,
    SIDE_GRASP_SPREAD,
    SPACE_GRASP_SPREAD,
    front_graspable,
    turn,
)
from shared.domain.relations import locate
from shared.schemas import Action, Category, Pose, Region, RegionKind, Scene
from shared.schemas.outcome import Sampler
from shared.schemas.plan import next_place
from shared.world.robot import PALM_DEPTH, PALM_HALF_THICKNESS

SIDE_GRASP_CLEARANCE = 0.03  # grip at least this high on an item
SIDE_GRASP_TILT = (0.0, 0.9)  # rad below horizontal
# Inside a storage space an item too wide for a straight-in grasp is taken from the nearest
# heading whose grasp fits, found in FIT_STEP steps, then up to FIT_JITTER further round.
FIT_STEP = math.radians(0.25)
FIT_JITTER = 0.05
TOP_GRASP_PROBABILITY = 0.25  # side grasps are the ones that fit into fridges
SPACE_GRASP_TILT = (0.0, 0.35)  # rad below horizontal, under shelves and ceilings
GRASP_DRAWS = 4
# An item reaching further toward the hand than the palm's face (a long item taken
# end-on, a box across its diagonal) is gripped nearer its near end instead of at its
# middle, PALM_CLEARANCE off the palm, with at least MIN_FINGER_OVERLAP of it between the
# fingers.
PALM_CLEARANCE = 0.004
MIN_FINGER_OVERLAP = 0.015
# Spaces entered from above (a sink's basin, a pot's inside): items go in and come out
# held from above; a side grasp would bring the hand down into the wall.
OPEN_TOP = frozenset({Category.SINK, Category.POT})
FLAT_ITEM = 0.06  # a non-food item lower than this is taken from above (no room for fingers)
SIDE_GRIP = (0.35, 0.75)  # a non-food side grasp closes this far up its body
KNOB_GRIP = 0.01  # a lid is gripped this far below its knob's top
TOP_GRIP_DEPTH = 0.015  # an item held from above for a basin or pot: this far below its top
TOP_LEAN = (0.0, 0.5)  # rad from vertical a grasp from above leans, into the row (+x)
TOP_LEAN_SPREAD = 0.6  # rad around +x that the lean points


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


def open_top(scene: Scene, region: Region) -> bool:
    """Whether a space is entered from above (a basin, a pot), not through a front."""
    return region.kind == RegionKind.SPACE and scene.body(region.body).category in OPEN_TOP


def fronted(scene: Scene, region: Region | None) -> bool:
    """Whether a region is a storage space reached through its open front (a fridge's, a
    cabinet's)."""
    return region is not None and region.kind == RegionKind.SPACE and not open_top(scene, region)


def some_grasp_fits(
    scene: Scene, body: str, pose: Pose, region: Region | None, into_space: bool, from_above: bool
) -> bool:
    """False only when no grasp `grasps` could draw has fingers that span the item: every
    draw would fail for width. The item stands at `pose` in `region`; `into_space` and
    `from_above` say how the plan places it next, as for `grasps`. Grasps from above fit
    any item (their fingers turn to its narrow side), so only an item held by side grasps
    alone (in a space, or placed into one next) can fail, and then only where no heading
    the draws can reach fits: straight in within the spread, an end within END_ON_EXTRA
    more (a heading turned to fit, inside a space, comes no farther round)."""
    item = scene.body(body)
    in_open_top = region is not None and open_top(scene, region)
    inside = fronted(scene, region)
    if item.category == Category.LID or from_above or in_open_top or not (inside or into_space):
        return True
    asset, params = ITEMS[item.asset.id], item.asset.params
    if not inside:
        return front_graspable(asset, params, pose.yaw, 0.0, SIDE_GRASP_SPREAD)
    across = inward_heading(scene, region.name) + math.pi / 2 - pose.yaw
    reach = SPACE_GRASP_SPREAD + END_ON_EXTRA
    return asset.narrowest_across(params, across - reach, across + reach) <= MAX_GRASP_WIDTH


def fitting_heading(
    asset: ItemAsset, params: dict, yaw: float, theta: float, rng: np.random.Generator
) -> float | None:
    """A side-grasp heading turned from `theta` as little as the fingers allow (they close
    across the heading and must span the item within MAX_GRASP_WIDTH), either way round at
    random, then up to FIT_JITTER further round while they still span it; None if no
    heading within a quarter turn fits."""

    def fits(headings) -> np.ndarray:
        """Whether the fingers span the item at each heading (one or an array)."""
        across = np.asarray(headings) + math.pi / 2 - yaw
        return asset.widths_across(params, across) <= MAX_GRASP_WIDTH

    steps = np.arange(int(math.pi / 2 / FIT_STEP) + 1)

    def nearest(sign: float) -> float | None:
        headings = theta + sign * steps * FIT_STEP
        fitting = fits(headings)
        return float(headings[np.argmax(fitting)]) if fitting.any() else None

    edges = [(sign, t) for sign in (1.0, -1.0) if (t := nearest(sign)) is not None]
    if not edges:
        return None
    sign, t = edges[int(rng.integers(len(edges)))]
    further = t + sign * rng.uniform(0.0, FIT_JITTER)
    return further if fits(further) else t


def inward_heading(scene: Scene, region_name: str) -> float:
    """Direction to reach into a region: through a fridge's or cabinet's open front, or
    across a table, a counter, a basin or a pot from the room side (-x)."""
    region = scene.region(region_name)
    if fronted(scene, region):
        return scene.body(region.body).pose.yaw + math.pi
    return 0.0


def next_region(scene: Scene, actions: Sequence[Action], obj: str, index: int) -> Region | None:
    """The region of the plan's next place of `obj` after action `index`, if any."""
    name = next_place(actions, obj, index)
    return scene.region(name) if name is not None else None


def placed_into_space(ctx: Context, obj: str, index: int) -> bool:
    """Whether the plan's next place of `obj` after action `index` is through a space's
    front."""
    return fronted(ctx.scene, next_region(ctx.scene, ctx.actions, obj, index))


def placed_from_above(ctx: Context, obj: str, index: int) -> bool:
    """Whether the plan's next place of `obj` after action `index` is into a basin or pot."""
    region = next_region(ctx.scene, ctx.actions, obj, index)
    return region is not None and open_top(ctx.scene, region)


def grasps(
    ctx: Context, body: str, index: int, into_space: bool = False, from_above: bool = False
) -> Iterator[Grasp]:
    """Candidate grasps.

    Top grasps come straight down; side grasps come from the robot's side, level or
    tilted down (a level hand low over a table puts the wrist into it; a tilted one
    still reaches in under a shelf). Inside a storage space the hand can only come in
    through the open front, nearly level: side grasps only, close to the inward axis.
    An item that the plan places into a space next is held the same way (the grasp is
    kept through the place), so its grasps are nearly level side grasps too. In or into
    a basin or a pot (`from_above`) the hand comes from above: top grasps only, as for
    flat items (medicine boxes) and a lid (by its knob)."""
    rng = ctx.rng
    item = ctx.scene.body(body)
    asset, params = ITEMS[item.asset.id], item.asset.params
    height = asset.height(params)
    pose = ctx.world.pose(body)
    if item.category == Category.LID:
        yield from _lid_grasps(rng, params)
        return
    region = locate(ctx.scene, body, pose)
    inside = fronted(ctx.scene, region)
    heading = inward_heading(ctx.scene, region.name) if inside else 0.0
    spread = SPACE_GRASP_SPREAD if inside else SIDE_GRASP_SPREAD
    tilts = SPACE_GRASP_TILT if inside or into_space else SIDE_GRASP_TILT
    top = 0.0 if inside or into_space else TOP_GRASP_PROBABILITY
    food = item.category == Category.FOOD
    in_open_top = region is not None and open_top(ctx.scene, region)
    flat = not food and height < FLAT_ITEM and not (inside or into_space)
    if from_above or in_open_top or flat:
        top = 1.0

    round_item = asset.width_across(params, 0.0) == asset.width_across(params, math.pi / 2)

    def fits(opening_yaw: float) -> bool:
        return asset.width_across(params, opening_yaw - pose.yaw) <= MAX_GRASP_WIDTH

    def off(t: float) -> float:
        return turn(t, heading)

    for _ in range(GRASP_DRAWS):
        if rng.random() < top:
            # Fingers close across the item's narrow side (any side of a round item).
            yaw = pose.yaw + math.pi / 2 + rng.uniform(-0.15, 0.15)
            yaw += math.pi * int(rng.integers(2))
            if not fits(yaw) or (top == 1.0 and round_item):
                # Into a basin or a pot every grasp is from above: turn the fingers any
                # way round a round item, past whatever stands beside it.
                yaw = rng.uniform(-math.pi, math.pi)
            elif top == 1.0:
                # ... and across either side of a box that fits between the fingers.
                sides = [pose.yaw + k * math.pi / 2 for k in range(4)]
                sides = [t for t in sides if fits(t)]
                yaw = sides[int(rng.integers(len(sides)))] + rng.uniform(-0.15, 0.15)
            if top < 1.0:
                yield Grasp(
                    f"top-{yaw:.2f}",
                    np.array([0.0, 0.0, -1.0]),
                    np.array([math.cos(yaw), math.sin(yaw), 0.0]),
                    max(height - 0.025, height / 2),
                )
                continue
            # Held from above for a basin or a pot: high on the item, so the palm stays
            # over the rim, and leaning into the row for reach.
            grip = max(height - TOP_GRIP_DEPTH, height / 2)
            # Out of a basin or a pot the hand may lean any way, away from a wall close by.
            spread = math.pi if in_open_top else TOP_LEAN_SPREAD
            yield _from_above(rng, f"top-{yaw:.2f}", yaw, grip, spread)
            continue
        theta = heading + rng.uniform(-spread, spread)
        if not fits(theta + math.pi / 2):
            # Too wide to take straight in. Inside a space, turn as little as the fingers
            # allow: a box standing at 45 degrees is taken from 15-30 degrees round, where
            # the arm still gets through the front. Elsewhere a long item is taken end-on:
            # along its long axis, from the end nearer the usual heading, when that is not
            # too far round.
            if inside:
                theta = fitting_heading(asset, params, pose.yaw, theta, rng)
            else:
                ends = (
                    pose.yaw + k * math.pi + rng.uniform(-END_ON_JITTER, END_ON_JITTER)
                    for k in (0, 1)
                )
                theta = min(ends, key=off)
            if theta is None or off(theta) > spread + END_ON_EXTRA:
                ctx.fail(index, Sampler.GRASP_WIDTH)
                continue
        tilt = rng.uniform(*tilts)
        approach = np.array(
            [math.cos(theta) * math.cos(tilt), math.sin(theta) * math.cos(tilt), -math.sin(tilt)]
        )
        if food:
            grip = max(rng.uniform(0.5, 1.0) * height - 0.01, SIDE_GRASP_CLEARANCE)
        else:  # on the body, below a bottle's shoulder or a jar's cap
            grip = max(rng.uniform(*SIDE_GRIP) * asset.body_height(params), SIDE_GRASP_CLEARANCE)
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


def _lid_grasps(rng: np.random.Generator, params: dict) -> Iterator[Grasp]:
    """A lid is taken from above by its knob, the fingers closing across it from any side."""
    grip = params["t"] + params["knob_h"] - KNOB_GRIP
    for _ in range(GRASP_DRAWS):
        yield _from_above(rng, "knob", rng.uniform(-math.pi, math.pi), grip, TOP_LEAN_SPREAD)


def _from_above(
    rng: np.random.Generator, name: str, yaw: float, grip: float, spread: float
) -> Grasp:
    """A grasp from above leaning up to TOP_LEAN, within `spread` of into the row (+x),
    the fingers closing along `yaw` (kept level: across the approach)."""
    lean = rng.uniform(*TOP_LEAN)
    heading = rng.uniform(-spread, spread)
    approach = np.array(
        [math.sin(lean) * math.cos(heading), math.sin(lean) * math.sin(heading), -math.cos(lean)]
    )
    opening = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    opening -= np.dot(opening, approach) * approach
    return Grasp(
        f"{name}-{yaw:.2f}-lean-{lean:.2f}",
        approach,
        opening / np.linalg.norm(opening),
        grip,
    )
