"""Problem generators for the Fridges problem sets: table-to-fridge and fridge-to-fridge,
and fridge-to-fridge-stapler (fridge-to-fridge with a stapler as the goal item: a category
no training set has, for the paper's zero-shot test).

The paper's randomisation: two tables of random assets and heights with small fridges on
them, food on tables or inside fridges, every door closed with probability 0.5 or else
open at a uniform fraction of (here: the first 45% of) its range, a random robot base
pose. Doors, food and the robot are resampled until the initial state is collision-free,
with a bounded number of attempts.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from services.planner.problems.errors import SamplingFailed
from services.planner.problems.state import item_names, label_stem, rounded, with_state
from shared.assets import FOODS, FRIDGES, ITEMS, STAPLERS, TABLES
from shared.assets.fridge import WALL, FridgeAsset
from shared.assets.sampling import uniform
from shared.domain.grasp_fit import front_graspable
from shared.schemas import AABB, Body, Category, Literal, Pose, Problem, Region, RobotConfig, Scene
from shared.world import World
from shared.world.robot import HAND_HALF_WIDTH, TUCKED_ARM

WORLD_BOUNDS = AABB(lower=(-2.0, -2.5, 0.0), upper=(2.0, 2.5, 2.0))
MAX_DOORS = 5
# table-to-fridge: how often a second table, and a second fridge on it, stand in the scene.
# The paper's scenes always have both ("a second table with a second fridge or cabinet";
# we have no cabinets); their doors are what a length-ordered planner wastes time on.
# Drawn all the same, so each seed's random stream stays as it was with rarer seconds.
SECOND_TABLE = 1.0
SECOND_FRIDGE = 1.0
MAX_ATTEMPTS = 300  # door, item and robot draws per layout
LAYOUT_ATTEMPTS = 5  # layouts (tables, fridges, items) per seed
REACH_BAND = 0.22  # how deep onto a table items are placed, from its front edge
FRIDGE_REACH_BAND = 0.25  # how deep into a fridge items are placed, from its opening
DOOR_SWING_MARGIN = 0.12  # clearance kept between items on tables and a door's arc
LIFT = 0.001  # objects are placed this far above their support, so resting is not contact
# An open door stands at a uniform fraction of its range up to this one: mostly partly open,
# in the way of an arm reaching in (the paper's "partially open doors that block"), so that a
# length-ordered planner still has doors to learn about once the robot reaches well. At 0.6
# a quarter of table-to-fridge problems needed no pull at all and only 35% refined two or
# more infeasible plans first (issue 3 asks for half); at 0.45, 50% (bench/README).
OPEN_FRACTION = 0.45
# A level hand reaching into a fridge carries its wrist (panda_link5-6: from 16 cm behind
# the grasp centre, 16.5 cm tall across the hand) into the compartment once the grasp is
# that deep, and a compartment lower than LOW_COMPARTMENT has no room for it: items in one
# stand at most SHALLOW_REACH behind the opening. Measured with the refiner: an apple in a
# 14.3 cm retro-fridge compartment is picked up to 19 cm deep, in a 15.7 cm one to 22 cm,
# in 22.5 cm ones at 25 cm (the deepest drawn).
LOW_COMPARTMENT = 0.2
SHALLOW_REACH = 0.17


@dataclass(frozen=True)
class FridgesSet:
    name: str
    goal_from_fridge: bool  # fridge-to-fridge: the goal item starts inside another fridge
    stream: int  # separates the random streams of the sets for the same seed
    # The goal item's category: food, or (the unseen-category set) a stapler; a second
    # item, when there is one, is always food.
    goal_category: Category = Category.FOOD


SETS = {
    s.name: s
    for s in [
        FridgesSet("table-to-fridge", False, 1),
        FridgesSet("fridge-to-fridge", True, 2),
        FridgesSet("fridge-to-fridge-stapler", True, 3, Category.STAPLER),
    ]
}


@dataclass
class _Furniture:
    bodies: list[Body]
    regions: list[Region]
    fridges: list[tuple[Body, FridgeAsset, Region]]
    tables: list[tuple[Body, Region]]


def generate(spec: FridgesSet, seed: int) -> Problem:
    rng = np.random.default_rng([seed, spec.stream])
    failure: SamplingFailed | None = None
    for _ in range(LAYOUT_ATTEMPTS):
        try:
            return _generate(spec, seed, rng)
        except SamplingFailed as err:  # this layout leaves no room: draw another
            failure = err
    raise SamplingFailed(f"{LAYOUT_ATTEMPTS} layouts tried; the last: {failure}")


def _generate(spec: FridgesSet, seed: int, rng: np.random.Generator) -> Problem:
    furniture = _furniture(spec, rng)
    n_food = 1 + int(rng.random() < 0.5)
    if spec.goal_category == Category.FOOD:
        food_assets = [FOODS[k] for k in rng.choice(sorted(FOODS), size=n_food, replace=False)]
    else:
        goal_asset = STAPLERS[str(rng.choice(sorted(STAPLERS)))]
        others = [FOODS[str(k)] for k in rng.choice(sorted(FOODS), size=n_food - 1)]
        food_assets = [goal_asset, *others]
    food_params = [a.sample_params(rng) for a in food_assets]
    names = item_names([label_stem(a.label) for a in food_assets])
    foods = [
        a.build(n, p, Pose(), rng) for a, p, n in zip(food_assets, food_params, names, strict=True)
    ]

    # Where each item starts: the goal item by the set's rule, a second one anywhere.
    fridge_spaces = [space for _, _, space in furniture.fridges]
    start_kind = ["fridge" if spec.goal_from_fridge else "table"]
    if n_food == 2:
        start_kind.append(("fridge", "table")[int(rng.integers(2))])
    start_fridge = int(rng.integers(len(furniture.fridges)))
    goal_fridges = [
        i for i in range(len(fridge_spaces)) if not spec.goal_from_fridge or i != start_fridge
    ]
    goal_space = fridge_spaces[goal_fridges[int(rng.integers(len(goal_fridges)))]]

    scene = Scene(
        bounds=WORLD_BOUNDS,
        bodies=[*furniture.bodies, *foods],
        regions=furniture.regions,
        robot=RobotConfig(base=(-1.0, 0.0, 0.0), arm=list(TUCKED_ARM)),
    )
    with World(scene, visuals=False) as world:
        scene = _settle(world, scene, furniture, foods, food_params, start_kind, start_fridge, rng)
    goal = [Literal(predicate="In", args=(foods[0].name, goal_space.name))]
    return Problem(problem_set=spec.name, seed=seed, scene=scene, goal=goal)


def _furniture(spec: FridgesSet, rng: np.random.Generator) -> _Furniture:
    n_tables = 2 if spec.goal_from_fridge else 1 + int(rng.random() < SECOND_TABLE)
    table_assets = [TABLES[k] for k in rng.choice(sorted(TABLES), size=n_tables)]
    table_params = [a.sample_params(rng) for a in table_assets]
    gap = uniform(rng, (0.2, 0.6))
    widths = [p["width"] for p in table_params]
    ys = [0.0] if n_tables == 1 else [-(widths[0] + gap) / 2, (widths[1] + gap) / 2]
    tables = []
    for i, (asset, params, y) in enumerate(zip(table_assets, table_params, ys, strict=True)):
        x = params["depth"] / 2 + (0.0 if i == 0 else uniform(rng, (-0.1, 0.1)))
        tables.append(asset.build(f"table{i + 1}", params, Pose(x=x, y=round(y, 4)), rng))

    has_fridge = (
        [True] if n_tables == 1 else [True, spec.goal_from_fridge or rng.random() < SECOND_FRIDGE]
    )
    fridges = []
    doors = 0
    for i, ((table, _), wanted) in enumerate(zip(tables, has_fridge, strict=True)):
        if not wanted:
            continue
        asset = FRIDGES[str(rng.choice(sorted(FRIDGES)))]
        while doors + asset.n_doors > MAX_DOORS - (len(has_fridge) - 1 - i):
            asset = FRIDGES[str(rng.choice(sorted(FRIDGES)))]
        doors += asset.n_doors
        params = asset.sample_params(rng)
        t = table.asset.params
        inset = uniform(rng, (0.02, max(0.021, min(0.12, t["depth"] - params["depth"]))))
        slack = max(0.0, t["width"] / 2 - params["width"] / 2 - 0.03)
        pose = Pose(
            x=round(table.pose.x - t["depth"] / 2 + inset + params["depth"] / 2, 4),
            y=round(table.pose.y + uniform(rng, (-slack, slack)), 4),
            z=round(t["height"] + LIFT, 4),
            yaw=math.pi,  # the open front faces the robot's side of the room (-x)
        )
        body, space = asset.build(f"fridge{len(fridges) + 1}", params, pose, rng)
        fridges.append((body, asset, space))
    return _Furniture(
        bodies=[t for t, _ in tables] + [f for f, _, _ in fridges],
        regions=[r for _, r in tables] + [s for _, _, s in fridges],
        fridges=fridges,
        tables=tables,
    )


def _settle(
    world: World,
    scene: Scene,
    furniture: _Furniture,
    foods: list[Body],
    food_params: list[dict],
    start_kind: list[str],
    start_fridge: int,
    rng: np.random.Generator,
) -> Scene:
    """Resample doors, food poses and the robot until nothing interpenetrates."""
    seen: Counter[tuple[str, str]] = Counter()
    doors = [
        (f"{body.name}::{link.name}", link.joint.upper)
        for body, _, _ in furniture.fridges
        for link in body.doors
    ]
    for _ in range(MAX_ATTEMPTS):
        angles = {
            name: 0.0 if rng.random() < 0.5 else uniform(rng, (0.0, OPEN_FRACTION * upper))
            for name, upper in doors
        }
        poses = {}
        for i, (food, params, kind) in enumerate(zip(foods, food_params, start_kind, strict=True)):
            fridge = start_fridge if i == 0 else int(rng.integers(len(furniture.fridges)))
            poses[food.name] = (
                _pose_in_fridge(furniture.fridges[fridge], food, params, rng, goal=i == 0)
                if kind == "fridge"
                else _pose_on_table(
                    furniture.tables[int(rng.integers(len(furniture.tables)))], food, params, rng
                )
            )
        base = _robot_base(furniture, rng)
        if any(p is None for p in poses.values()):
            seen[("food", "no room in its region")] += 1
            continue
        for name, angle in angles.items():
            world.set_door(name, angle)
        for name, pose in poses.items():
            world.set_pose(name, pose)
        world.robot.set_base(*base)
        collisions = world.collisions()
        swept = _in_door_swing(furniture, poses, start_kind)
        if not collisions and swept is None:
            return with_state(scene, angles, poses, base)
        seen.update(collisions or [swept])
    worst = ", ".join(f"{a}-{b} ({n}x)" for (a, b), n in seen.most_common(3))
    raise SamplingFailed(
        f"no collision-free initial state in {MAX_ATTEMPTS} attempts (most frequent: {worst}); "
        "use larger tables or smaller items for this set, or raise MAX_ATTEMPTS"
    )


def _in_door_swing(
    furniture: _Furniture, poses: dict[str, Pose], start_kind: list[str]
) -> tuple[str, str] | None:
    """An item on a table within a door's swing: the door can only open further (there is
    no close action), so it would wall the item in for good. Such states are resampled,
    as the paper resamples doors, so that every problem stays solvable."""
    on_tables = [name for name, kind in zip(poses, start_kind, strict=True) if kind == "table"]
    for body, _, _ in furniture.fridges:
        for door in body.doors:
            hinge = body.pose.compose(door.joint.origin)
            reach = door.shapes[0].half_extents[1] * 2 + DOOR_SWING_MARGIN
            for item in on_tables:
                pose = poses[item]
                if math.hypot(pose.x - hinge.x, pose.y - hinge.y) < reach:
                    return (f"{body.name}::{door.name}", item)
    return None


def _pose_on_table(table: tuple[Body, Region], food: Body, params: dict, rng) -> Pose | None:
    body, top = table
    radius = ITEMS[food.asset.id].footprint_radius(params) + 0.01
    hx, hy = top.half_extents[0] - radius, top.half_extents[1] - radius
    if hx <= 0 or hy <= 0:
        return None
    # Items stand near the front edge (the room side, -x), where an arm can reach them.
    local = Pose(
        x=uniform(rng, (-hx, min(hx, -hx + REACH_BAND))),
        y=uniform(rng, (-hy, hy)),
        z=top.box_pose.z + LIFT,
        yaw=uniform(rng, (-math.pi, math.pi)),
    )
    return rounded(body.pose.compose(local))


STAPLER_TURN = 0.3  # rad a stapler in a fridge turns from pointing in


def _pointing_in(yaw: float) -> float:
    """A stapler (longer than the hand opens) stands in a fridge pointing in, either end
    first, within STAPLER_TURN: the hand, coming in level through the front, can only take
    it end-on. The same draw as any item's yaw, folded (the other sets' draws unchanged)."""
    return yaw / math.pi * STAPLER_TURN + (math.pi if yaw < 0 else 0.0)


def _pose_in_fridge(
    fridge: tuple[Body, FridgeAsset, Region], food: Body, params: dict, rng, goal: bool = True
) -> Pose | None:
    body, asset, _ = fridge
    p = body.asset.params
    food_asset = ITEMS[food.asset.id]
    levels = [(z, free) for z, free in asset.levels(p) if free > food_asset.height(params) + 0.02]
    if not levels:
        return None
    radius = food_asset.footprint_radius(params) + 0.01
    # The open front is the body frame's +x end: items stand within reach of it.
    x_lo, x_hi = -p["depth"] / 2 + WALL + radius, p["depth"] / 2 - radius - 0.01
    x_lo = max(x_lo, p["depth"] / 2 - FRIDGE_REACH_BAND)
    # A side grasp needs room for the hand between the item and the side walls.
    hy = p["width"] / 2 - WALL - max(radius, HAND_HALF_WIDTH)
    if x_lo >= x_hi or hy <= 0:
        return None
    x, y = uniform(rng, (x_lo, x_hi)), uniform(rng, (-hy, hy))
    z, free = levels[int(rng.integers(len(levels)))]
    yaw = uniform(rng, (-math.pi, math.pi))
    if food.category == Category.STAPLER:
        yaw = _pointing_in(yaw)
    local = Pose(x=x, y=y, z=z + LIFT, yaw=yaw)
    # The goal item out of reach, deep in a compartment too low for the wrist: the caller
    # draws again (rejected after the draws, so that every other state stays as it was; a
    # second item may stay deep, as nothing needs to take it out).
    if goal and free < LOW_COMPARTMENT and p["depth"] / 2 - x > SHALLOW_REACH:
        return None
    # The goal item lying with a side too wide for the fingers to the front and too far
    # round to be taken end-on: no grasp could take it out (the hand comes in level
    # through the front, the body frame's +x end, heading -x). Drawn again, as above.
    if goal and not front_graspable(food_asset, params, yaw, math.pi):
        return None
    return rounded(body.pose.compose(local))


def _robot_base(furniture: _Furniture, rng) -> tuple[float, float, float]:
    ys = [t.pose.y for t, _ in furniture.tables]
    return (
        uniform(rng, (-1.3, -0.55)),
        uniform(rng, (min(ys) - 0.4, max(ys) + 0.4)),
        uniform(rng, (-math.pi / 3, math.pi / 3)),
    )
