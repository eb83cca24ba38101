"""The place sampler: a free placement on a surface or a shelf, keeping the grasp, with
the reach and the retreat of the empty hand."""

from __future__ import annotations

import math

import numpy as np

from services.planner.refinement import arm, base
from services.planner.refinement.collision import Attachment
from services.planner.refinement.context import Context, Step
from services.planner.refinement.grasp import (
    SPACE_GRASP_SPREAD,
    TOP_LEAN_SPREAD,
    fronted,
    inward_heading,
    open_top,
)
from shared.assets import CARCASSES, ITEMS
from shared.assets.fridge import WALL
from shared.domain.relations import region_frame
from shared.schemas import Action, Category, Pose, RegionKind, Scene
from shared.schemas.outcome import Sampler
from shared.schemas.solution import Binding, Segment
from shared.world.robot import HAND_HALF_WIDTH, TUCKED_ARM

SPACE_REACH_DEPTH = 0.25  # placements inside a space stay this close to its open front
# No level lower than this (world z) is drawn: a level hand 10 cm inside a front reaches a
# grasp under 12 cm from no base pose, even with nothing in the way, and one at 20 cm from
# half of them (IK from base poses 0.25-0.95 m back). The floor of a base cabinet or a mini
# fridge (2 cm up) is out of reach; a fridge on a table (0.3 m or more) never is. The
# Kitchens generator keeps goals and items off such levels by the same number.
MIN_LEVEL_Z = 0.18
OPEN_TOP_MARGIN = 0.01  # an item placed into a basin or a pot clears its walls by this much
SURFACE_HEADING_SPREAD = 0.5  # rad around the room side for a side grasp onto a table
PLACEMENT_DRAWS = 4
# A hand pointing more steeply down than this (cos of 0.55 rad) is a grasp from above;
# side grasps tilt at most 0.9 rad (grasp.SIDE_GRASP_TILT).
LEANING = 0.85

Placement = tuple[float, float, float, float]  # x, y, z, yaw


def placement(
    scene: Scene, obj: str, region_name: str, rng: np.random.Generator
) -> Placement | None:
    """A placement of `obj` in the region that fits its footprint (collisions unchecked),
    or None when it cannot fit."""
    region = scene.region(region_name)
    item = scene.body(obj)
    radius = ITEMS[item.asset.id].footprint_radius(item.asset.params) + 0.01
    height = ITEMS[item.asset.id].height(item.asset.params)
    frame = region_frame(scene, region)
    hx, hy, _hz = region.half_extents
    if open_top(scene, region):
        return _on_floor(scene, region, radius, rng)
    if region.kind == RegionKind.SURFACE:
        levels = [0.0]
    else:
        body = scene.body(region.body)
        asset = CARCASSES[body.asset.id]
        levels = [
            z - region.box_pose.z
            for z, free in asset.levels(body.asset.params)
            if free > height + 0.02 and body.pose.z + z >= MIN_LEVEL_Z
        ]
        hx -= WALL / 2
    # Inside a space, keep room for the hand between the item and the side walls.
    side = max(radius, HAND_HALF_WIDTH) if region.kind == RegionKind.SPACE else radius
    if not levels or hx <= radius or hy <= side:
        return None
    # ... and within reach of its open front (the frame's +x end).
    back = (
        max(-hx + radius, hx - SPACE_REACH_DEPTH)
        if region.kind == RegionKind.SPACE
        else -hx + radius
    )
    local = Pose(
        x=float(rng.uniform(back, hx - radius)),
        y=float(rng.uniform(-hy + side, hy - side)),
        z=float(levels[int(rng.integers(len(levels)))]) + 0.002,
    )
    world = frame.compose(local)
    return (world.x, world.y, world.z, 0.0)


def _on_floor(scene: Scene, region, radius: float, rng: np.random.Generator) -> Placement | None:
    """A placement on the floor of a basin (its box) or a pot (the circle inside its wall)."""
    hx, hy, hz = region.half_extents
    room_x, room_y = hx - radius - OPEN_TOP_MARGIN, hy - radius - OPEN_TOP_MARGIN
    if room_x <= 0 or room_y <= 0:
        return None
    if scene.body(region.body).category == Category.POT:
        r, angle = min(room_x, room_y) * math.sqrt(rng.random()), rng.uniform(-math.pi, math.pi)
        x, y = r * math.cos(angle), r * math.sin(angle)
    else:
        x, y = rng.uniform(-room_x, room_x), rng.uniform(-room_y, room_y)
    world = region_frame(scene, region).compose(Pose(x=float(x), y=float(y), z=-hz + 0.002))
    return (world.x, world.y, world.z, 0.0)


def place(ctx: Context, action: Action, index: int, held: Attachment | None) -> Step | None:
    obj, region = action.args
    if held is None or held.body != obj:
        ctx.fail(index, Sampler.HOLDING)
        return None
    world = ctx.world
    c = world.client
    start_base = world.robot.base()
    into = fronted(ctx.scene, ctx.scene.region(region))
    inside = ctx.scene.region(region).kind == RegionKind.SPACE
    distance = arm.SPACE_APPROACH if inside else arm.APPROACH
    if into and _held_from_above(c, held):
        # A hand pointing down cannot carry an item in through a front (a lid by its knob).
        ctx.fail(index, Sampler.PLACEMENT)
        return None
    for _ in range(PLACEMENT_DRAWS):
        spot = placement(ctx.scene, obj, region, ctx.rng)
        if spot is None:
            ctx.fail(index, Sampler.PLACEMENT)
            return None
        x, y, z, _ = spot
        # Keep the grasp: the item's new pose fixes where the hand must be. Turn the
        # item so that a side grasp reaches in from the open side of the region.
        inv = c.invertTransform(*held.grasp_to_body)
        _, hand0 = c.multiplyTransforms((0, 0, 0), (0, 0, 0, 1), *inv)
        approach0 = np.array(c.getMatrixFromQuaternion(hand0)).reshape(3, 3)[:, 2]
        level = math.hypot(approach0[0], approach0[1])
        if abs(approach0[2]) > LEANING and level > 1e-3:
            # A grasp from above leaning into the row: lean it the same way again.
            yaw = float(ctx.rng.uniform(-TOP_LEAN_SPREAD, TOP_LEAN_SPREAD))
            yaw -= math.atan2(approach0[1], approach0[0])
        elif abs(approach0[2]) > 0.7:
            yaw = float(ctx.rng.uniform(-math.pi, math.pi))
        else:
            spread = SPACE_GRASP_SPREAD if into else SURFACE_HEADING_SPREAD
            heading = inward_heading(ctx.scene, region) + float(ctx.rng.uniform(-spread, spread))
            yaw = heading - math.atan2(approach0[1], approach0[0])
        body_quat = c.getQuaternionFromEuler((0, 0, yaw))
        hand_pos, hand_quat = c.multiplyTransforms((x, y, z), body_quat, *inv)
        approach = np.array(c.getMatrixFromQuaternion(hand_quat)).reshape(3, 3)[:, 2]
        blocked = _blocked(
            ctx, obj, Pose(x=x, y=y, z=z, yaw=c.getEulerFromQuaternion(body_quat)[2])
        )
        if blocked:
            ctx.fail(index, Sampler.PLACEMENT)
            continue
        at = base.base_for(ctx, hand_pos, approach, index, held)
        if at is None:
            continue
        reached = arm.reach(
            ctx, at, hand_pos, hand_quat, approach, index, held, frozenset(), distance
        )
        if reached is None:
            continue
        motion, line = reached
        world.robot.set_arm(line[-1])
        ctx.checker.place_attached(held)
        placed = world.pose(obj)
        retreat = arm.retreat(ctx, line, None, index, touching=frozenset({obj}))
        if retreat is None:
            continue
        path = base.base_path(ctx, start_base, at, held, index)
        if path is None:
            continue
        segments = [
            Segment(kind="base", action=index, base=path, arm=[TUCKED_ARM], held=obj),
            Segment(kind="arm", action=index, base=[at], arm=motion, held=obj),
            Segment(kind="approach", action=index, base=[at], arm=line, held=obj),
            Segment(kind="retreat", action=index, base=[at], arm=list(reversed(line))),
            Segment(kind="arm", action=index, base=[at], arm=retreat),
        ]
        binding = Binding(action=index, text=str(action), base=at, pose=placed.as_tuple())
        return Step(binding, segments, None)
    return None


def _held_from_above(c, held: Attachment) -> bool:
    """Whether the hand holds the item from above (a lid by its knob, an item for a pot)."""
    inv = c.invertTransform(*held.grasp_to_body)
    _, hand = c.multiplyTransforms((0, 0, 0), (0, 0, 0, 1), *inv)
    return np.array(c.getMatrixFromQuaternion(hand)).reshape(3, 3)[2, 2] < -LEANING


def _blocked(ctx: Context, obj: str, pose: Pose) -> list[str]:
    """The parts the item would penetrate at `pose`, the robot out of the way; each is
    counted once more in the failure report's blame."""
    world = ctx.world
    with world.saved():
        world.robot.set_base(100, 100, 0)
        world.set_pose(obj, pose)
        pairs = world.collisions()
    blocked = sorted({a for pair in pairs for a in pair if obj in pair and a != obj})
    ctx.checker.blame(*blocked)
    return blocked
