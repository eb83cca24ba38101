"""Problem generators for the Kitchens problem sets (the paper's other five).

A kitchen is a row of lower furniture along one wall (the wall at +x, the fronts at x = 0
facing the robot's side, -x), its unit types drawn from a Markov chain: a sink base with
its basin in the counter, base cabinets, a dishwasher, an oven whose cooktop carries a
pot with its lid on, a tall cabinet at an end, a mini fridge. Counter tops cover the row
(not the tall cabinet), wall cabinets hang above some of it. Every cabinet and fridge
interior is a storage space, as are the basin and the pot's inside; the counter tops are
surfaces. Movables: 2 food items, 1 bottle, 2 medicine boxes and the lid.

Each set puts its goal items and obstacles where its plans fail on purpose (see
docs/kitchens.md): storage goals have doors shut or only partly open (every door is shut
with probability 0.5, else open at a uniform fraction of the first OPEN_FRACTION of its
range); the pot always has its lid on, and for counter-to-pot sometimes an object inside;
the sink holds more than two objects in the sink sets; a goal item always fits its
target's footprint. Doors, items and the robot are resampled until the initial state is
collision-free, with a bounded number of attempts; a kitchen whose storage goal is shut by
doors none of which the robot can pull is drawn again (`openable.py`).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from services.planner.problems.errors import SamplingFailed
from services.planner.problems.openable import unopenable_goal
from services.planner.problems.state import item_names, label_stem, rounded, with_state
from services.planner.refinement.place import MIN_LEVEL_Z
from services.planner.refinement.pull import BLOCKING_DEPTH
from shared.assets import (
    BASE_CABINETS,
    BOTTLES,
    COUNTERS,
    DISHWASHERS,
    FOODS,
    FRIDGES,
    LIDS,
    MEDICINES,
    OVENS,
    POTS,
    SINKS,
    TALL_CABINETS,
    WALL_CABINETS,
)
from shared.assets.carcass import WALL, CarcassAsset
from shared.assets.counter import CounterAsset, Hole
from shared.assets.items import ItemAsset
from shared.assets.pot import PotAsset
from shared.assets.sampling import uniform
from shared.domain.door_arcs import opening_floor
from shared.schemas import AABB, Body, Literal, Pose, Problem, Region, RobotConfig, Scene
from shared.world import World
from shared.world.robot import HAND_HALF_WIDTH, PALM_DEPTH, TUCKED_ARM

KITCHEN_BOUNDS = AABB(lower=(-2.5, -3.2, 0.0), upper=(2.0, 3.2, 2.6))
UNIT_TYPES = ("sink", "cabinet", "dishwasher", "oven", "tall", "fridge")
# The Markov chain over unit types, along the row from -y to +y: where a row starts, and what
# follows what (a dishwasher mostly beside the sink, cabinets between appliances).
START = {
    "cabinet": 0.3,
    "tall": 0.25,
    "sink": 0.15,
    "fridge": 0.15,
    "oven": 0.1,
    "dishwasher": 0.05,
}
TRANSITIONS = {
    "sink": {"dishwasher": 0.45, "cabinet": 0.35, "oven": 0.1, "fridge": 0.05, "tall": 0.05},
    "cabinet": {
        "cabinet": 0.2,
        "sink": 0.3,
        "oven": 0.3,
        "fridge": 0.1,
        "dishwasher": 0.05,
        "tall": 0.05,
    },
    "dishwasher": {"cabinet": 0.45, "sink": 0.3, "oven": 0.15, "fridge": 0.1},
    "oven": {"cabinet": 0.55, "sink": 0.15, "fridge": 0.1, "tall": 0.1, "dishwasher": 0.1},
    "tall": {"cabinet": 0.5, "fridge": 0.2, "sink": 0.15, "oven": 0.15},
    "fridge": {"cabinet": 0.5, "sink": 0.2, "oven": 0.2, "tall": 0.1},
}
ROW_LENGTHS = (5, 6)
CHAIN_ATTEMPTS = 2000  # chains drawn until one is a kitchen (one sink, one oven, ...)
DEPTH = (0.56, 0.62)  # of the row, front to wall
COUNTER_HEIGHT = (0.86, 0.92)
WALL_CABINET_GAP = (0.45, 0.55)  # from the counter top to the wall cabinets' bottom
WALL_CABINET_CHANCE = 0.6  # over each sink, cabinet, dishwasher and fridge unit
UNIT_GAP = 0.03  # between units: an opening door's hinge edge swings 2 cm past its carcass
SLAB_GAP = 0.002  # between neighbouring counter slabs
MAX_DOORS = 10
OPEN_FRACTION = 0.45  # an open door stands at a uniform fraction of this much of its range
MAX_ATTEMPTS = 300  # door, item and robot draws per layout
LAYOUT_ATTEMPTS = 5  # kitchens per seed
LIFT = 0.001  # objects are placed this far above their support, so resting is not contact
COUNTER_REACH_BAND = 0.3  # how deep onto a counter items are placed, from its front edge
SPACE_REACH_BAND = 0.25  # how deep into a cabinet or fridge, from its opening
MAX_LEVEL_Z = 1.55  # items stand on levels no higher than this (the arm's reach)
# ... and no lower than the refiner's place sampler draws (`place.MIN_LEVEL_Z`, 18 cm): the
# floor of a base cabinet or a mini fridge is out of reach, and a goal there was unsolvable.
SINK_OBJECTS = 3  # the sink sets: "obstacles in the sink until it holds more than two"
POT_OBJECT_CHANCE = 0.5  # counter-to-pot: an object under the lid
FIT_MARGIN = 0.01  # an item's footprint clears its region's sides by this much
# What the hand can reach in a pot, held from above (1.5 cm below the item's top, as the
# refiner grips it; its palm PALM_DEPTH above that). Putting an item in, the placement is
# drawn, its spot and turn too: a pot this wide inside (radius) takes the hand down into
# it; in a narrower one the hand dips at most HAND_DIP below the rim (measured: the 30
# counter-to-pot seeds refined every goal food whose palm stays within 4 cm of the rim).
# Taking an item out (from under the lid), its spot and turn are the scene's: the hand,
# 22 cm across its fingers (HAND_HALF_WIDTH), wider than any pot is inside, keeps its palm
# above the rim. With a dip allowed there, 5 of 30 counter-to-pot seeds asked for a
# medicine box no grasp could take out (palms 2.7-12.5 cm below the rims of pots 18-23 cm
# across, the box off the pot's axis and turned across the hand's span).
HAND_IN_POT = 0.105
HAND_DIP = 0.04
TOP_GRIP_DEPTH = 0.015
PLACE_TRIES = 30  # poses tried per item against the items already in its region
SWING_STEP = 0.1  # rad: a goal cabinet's door swing is checked at this spacing


@dataclass(frozen=True)
class KitchensSet:
    name: str
    stream: int  # separates the random streams of the sets for the same seed


SETS = {
    s.name: s
    for s in [
        KitchensSet("counter-to-storage", 4),
        KitchensSet("counter-to-pot", 5),
        KitchensSet("pot-to-storage", 6),
        KitchensSet("counter-to-sink", 7),
        KitchensSet("sink-to-storage", 8),
    ]
}


@dataclass(frozen=True)
class Storage:
    """A cabinet's or a fridge's interior, with the asset that says where its levels are."""

    body: Body
    asset: CarcassAsset
    region: Region


@dataclass(frozen=True)
class Basin:
    body: Body
    region: Region


@dataclass(frozen=True)
class PotOnHob:
    body: Body
    asset: PotAsset
    region: Region
    lid: Body  # built at its pose on the rim


@dataclass
class Kitchen:
    bodies: list[Body]
    regions: list[Region]
    storage: list[Storage]
    counters: list[tuple[Body, Region]]  # every surface, the cooktop with the pot included
    basin: Basin
    pot: PotOnHob
    row: tuple[float, float]  # y extent of the row


@dataclass(frozen=True)
class Item:
    body: Body
    asset: ItemAsset
    params: dict


@dataclass(frozen=True)
class Start:
    """Where an item starts: on a counter (any), in a storage space, the sink or the pot."""

    kind: str  # counter, storage, sink, pot
    storage: Storage | None = None


@dataclass
class Roles:
    starts: dict[str, Start] = field(default_factory=dict)
    goal: list[Literal] = field(default_factory=list)


def generate(spec: KitchensSet, seed: int) -> Problem:
    rng = np.random.default_rng([seed, spec.stream])
    failure: SamplingFailed | None = None
    for _ in range(LAYOUT_ATTEMPTS):
        try:
            return _generate(spec, seed, rng)
        except SamplingFailed as err:  # this kitchen leaves no room: draw another
            failure = err
    raise SamplingFailed(f"{LAYOUT_ATTEMPTS} kitchens tried; the last: {failure}")


def _generate(spec: KitchensSet, seed: int, rng: np.random.Generator) -> Problem:
    kitchen = build_kitchen(rng)
    items = _items(spec, kitchen, rng)
    roles = _roles(spec, kitchen, items, rng)
    scene = Scene(
        bounds=KITCHEN_BOUNDS,
        bodies=[*kitchen.bodies, *(i.body for i in items), kitchen.pot.lid],
        regions=kitchen.regions,
        robot=RobotConfig(base=(-1.0, 0.0, 0.0), arm=list(TUCKED_ARM)),
    )
    with World(scene, visuals=False) as world:
        scene = _settle(world, scene, kitchen, items, roles, rng)
    problem = Problem(problem_set=spec.name, seed=seed, scene=scene, goal=roles.goal)
    if (space := unopenable_goal(problem)) is not None:
        raise SamplingFailed(f"{space} is shut and none of its doors can be pulled")
    return problem


# --- the kitchen ------------------------------------------------------------------------
def row_types(rng: np.random.Generator) -> list[str]:
    """Unit types left to right, from the Markov chain, redrawn until the row is a kitchen:
    one sink, one oven, at most one dishwasher, fridge and tall cabinet (at an end), and
    somewhere to store things."""
    for _ in range(CHAIN_ATTEMPTS):
        n = int(rng.choice(ROW_LENGTHS))
        kinds = [_draw(rng, START)]
        while len(kinds) < n:
            kinds.append(_draw(rng, TRANSITIONS[kinds[-1]]))
        count = Counter(kinds)
        if (
            count["sink"] == 1
            and count["oven"] == 1
            and max(count["dishwasher"], count["fridge"], count["tall"]) <= 1
            and "tall" not in kinds[1:-1]
            and count["cabinet"] + count["fridge"] + count["tall"] >= 1
        ):
            return kinds
    raise SamplingFailed(f"no kitchen row in {CHAIN_ATTEMPTS} Markov chains")


def _draw(rng: np.random.Generator, probabilities: dict[str, float]) -> str:
    keys = sorted(probabilities)
    p = np.array([probabilities[k] for k in keys])
    return keys[int(rng.choice(len(keys), p=p / p.sum()))]


def _pick(rng: np.random.Generator, library: dict):
    return library[str(rng.choice(sorted(library)))]


UNIT_LIBRARIES = {
    "sink": SINKS,
    "cabinet": BASE_CABINETS,
    "dishwasher": DISHWASHERS,
    "oven": OVENS,
    "tall": TALL_CABINETS,
    "fridge": FRIDGES,
}
STORAGE_UNITS = ("cabinet", "tall", "fridge")
UNDER_WALL_CABINETS = ("sink", "cabinet", "dishwasher", "fridge")


@dataclass(frozen=True)
class _Style:
    """What every unit of one kitchen shares: depth, counter material and heights."""

    depth: float
    counter: CounterAsset
    slab: dict  # the counter's thickness and overhang
    counter_top: float
    carcass_height: float  # of the units under the counter


@dataclass(frozen=True)
class _Unit:
    kind: str
    asset: Any  # CarcassAsset, SinkAsset or ApplianceAsset, by kind
    params: dict
    y: float

    @property
    def width(self) -> float:
        return self.params["width"]


class _Names:
    """cabinet1, cabinet2, counter1: each stem numbered in order of building."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()

    def __call__(self, stem: str) -> str:
        self.counts[stem] += 1
        return f"{stem}{self.counts[stem]}"


def build_kitchen(rng: np.random.Generator) -> Kitchen:
    """A kitchen row with its counters, wall cabinets, basin, and the pot with its lid."""
    kinds = row_types(rng)
    depth = uniform(rng, DEPTH)
    counter = _pick(rng, COUNTERS)
    slab = counter.sample_params(rng)
    counter_top = uniform(rng, COUNTER_HEIGHT)
    style = _Style(
        depth, counter, slab, counter_top, round(counter_top - slab["thickness"] - LIFT, 4)
    )
    units = _units(kinds, style, rng)
    doors = sum(u.asset.n_doors for u in units if u.kind in STORAGE_UNITS)
    if doors > MAX_DOORS:
        raise SamplingFailed(f"{doors} doors in the row, over MAX_DOORS={MAX_DOORS}")
    names = _Names()
    bodies, storage, basin = _row(units, style, names, rng)
    slabs = _counters(units, style, names, rng)
    counters = [(body, top) for body, top in slabs if top is not None]
    walls = _wall_cabinets(units, style, MAX_DOORS - doors, names, rng)
    cooktop = next(c for c in counters if c[0].asset.params.get("cooktop"))
    pot = _pot_on(cooktop, names("pot"), names("lid"), rng)
    return Kitchen(
        bodies=[*bodies, *(b for b, _ in slabs), *(w.body for w in walls), basin.body, pot.body],
        regions=[
            *(top for _, top in counters),
            *(s.region for s in [*storage, *walls]),
            basin.region,
            pot.region,
        ],
        storage=[*storage, *walls],
        counters=counters,
        basin=basin,
        pot=pot,
        row=(units[0].y - units[0].width / 2, units[-1].y + units[-1].width / 2),
    )


def _units(kinds: list[str], style: _Style, rng) -> list[_Unit]:
    """Each unit's asset and parameters, laid out left to right UNIT_GAP apart, the row
    centred on y = 0. Units under the counter take its depth and height (a mini fridge keeps
    its own size), a tall cabinet the row's depth."""
    drawn = []
    for kind in kinds:
        asset = _pick(rng, UNIT_LIBRARIES[kind])
        params = asset.sample_params(rng)
        if kind == "tall":
            params["depth"] = style.depth
        elif kind != "fridge":
            params.update(depth=style.depth, height=style.carcass_height)
        drawn.append((kind, asset, params))
    widths = [p["width"] for _, _, p in drawn]
    left = -(sum(widths) + UNIT_GAP * (len(drawn) - 1)) / 2
    units = []
    for kind, asset, params in drawn:
        units.append(_Unit(kind, asset, params, round(left + params["width"] / 2, 4)))
        left += params["width"] + UNIT_GAP
    return units


def _row(
    units: list[_Unit], style: _Style, names: _Names, rng
) -> tuple[list[Body], list[Storage], Basin]:
    """The row's bodies, fronts at x = 0 (the body frames face -x: a body's +x is the
    world's -x), with the storage spaces of its cabinets and fridge, and the sink's basin."""
    bodies: list[Body] = []
    storage: list[Storage] = []
    basin: Basin | None = None
    for unit in units:
        pose = Pose(x=round(unit.params["depth"] / 2, 4), y=unit.y, yaw=math.pi)
        if unit.kind in STORAGE_UNITS:
            stem = "fridge" if unit.kind == "fridge" else "cabinet"
            body, space = unit.asset.build(names(stem), unit.params, pose, rng)
            bodies.append(body)
            storage.append(Storage(body, unit.asset, space))
        elif unit.kind == "sink":
            bodies.append(unit.asset.build_base(names("sinkbase"), unit.params, pose, rng))
            # The basin hangs from the counter top, basin_x in front of the unit's centre.
            basin_pose = Pose(
                x=round(pose.x - unit.asset.basin_x(unit.params), 4),
                y=unit.y,
                z=round(style.counter_top - unit.params["bowl"], 4),
                yaw=math.pi,
            )
            basin = Basin(*unit.asset.build_basin(names("sink"), unit.params, basin_pose, rng))
        else:
            bodies.append(unit.asset.build(names(unit.kind), unit.params, pose, rng))
    assert basin is not None  # row_types gives every row one sink
    return bodies, storage, basin


def _counters(
    units: list[_Unit], style: _Style, names: _Names, rng
) -> list[tuple[Body, Region | None]]:
    """A slab over every unit but a tall cabinet, reaching over the gap towards a
    neighbouring slab (not towards a tall cabinet, whose doors swing past its edge): the
    sink's with the basin's hole, the oven's its cooktop."""
    slabs = []
    reach = UNIT_GAP / 2 - SLAB_GAP / 2
    for i, unit in enumerate(units):
        if unit.kind == "tall":
            continue
        left_slab = i > 0 and units[i - 1].kind != "tall"
        right_slab = i + 1 < len(units) and units[i + 1].kind != "tall"
        lo = unit.y - unit.width / 2 - (reach if left_slab else 0.0)
        hi = unit.y + unit.width / 2 + (reach if right_slab else 0.0)
        slab_y = round((lo + hi) / 2, 4)
        overhang = style.slab["overhang"]
        params = {
            **style.slab,
            "width": round(hi - lo, 4),
            "depth": round(style.depth + overhang, 4),
        }
        pose = Pose(
            x=round((style.depth - overhang) / 2, 4),
            y=slab_y,
            z=round(style.carcass_height + LIFT, 4),
            yaw=math.pi,
        )
        hole = None
        if unit.kind == "sink":
            cut = unit.asset.hole(unit.params)
            # In the slab's frame: x from the slab's centre (overhang/2 in front of the
            # unit's), y mirrored by the half turn.
            hole = Hole(
                x=round(cut.x - overhang / 2, 4),
                y=round(slab_y - unit.y, 4),
                half_x=cut.half_x,
                half_y=cut.half_y,
            )
        slabs.append(
            style.counter.build(
                names("counter"), params, pose, rng, hole=hole, cooktop=unit.kind == "oven"
            )
        )
    return slabs


def _wall_cabinets(
    units: list[_Unit], style: _Style, doors_left: int, names: _Names, rng
) -> list[Storage]:
    """Wall cabinets, backs to the wall, over some of the units (not over the oven or a
    tall cabinet), each as wide as its unit, within the scene's door budget."""
    walls = []
    bottom = round(style.counter_top + uniform(rng, WALL_CABINET_GAP), 4)
    for unit in units:
        wanted = rng.random() < WALL_CABINET_CHANCE
        if unit.kind not in UNDER_WALL_CABINETS or not wanted:
            continue
        fitting = {k: a for k, a in WALL_CABINETS.items() if a.width[0] <= unit.width <= a.width[1]}
        if not fitting:
            continue
        asset = _pick(rng, fitting)
        if asset.n_doors > doors_left:
            continue
        doors_left -= asset.n_doors
        params = asset.sample_params(rng)
        params["width"] = unit.width
        pose = Pose(x=round(style.depth - params["depth"] / 2, 4), y=unit.y, z=bottom, yaw=math.pi)
        body, space = asset.build(names("cabinet"), params, pose, rng)
        walls.append(Storage(body, asset, space))
    return walls


def _pot_on(cooktop: tuple[Body, Region], pot_name: str, lid_name: str, rng) -> PotOnHob:
    """A pot somewhere on the cooktop (its wall and side handles on the slab; a long handle
    may reach beyond), and its lid on the rim."""
    slab, top = cooktop
    asset = _pick(rng, POTS)
    params = asset.sample_params(rng)
    disc = asset.outer_radius(params) + 0.04
    hx, hy = top.half_extents[0] - disc, top.half_extents[1] - disc
    local = Pose(
        x=uniform(rng, (-hx, hx)),
        y=uniform(rng, (-hy, hy)),
        z=top.box_pose.z + LIFT,
        yaw=uniform(rng, (-math.pi, math.pi)),
    )
    pose = rounded(slab.pose.compose(local))
    body, inside = asset.build(pot_name, params, pose, rng)
    lid_asset = LIDS[asset.lid_id]
    lid_params = asset.lid_params(params, rng)
    lid_pose = Pose(
        x=pose.x,
        y=pose.y,
        z=round(pose.z + asset.rim_height(params) + LIFT, 4),
        yaw=uniform(rng, (-math.pi, math.pi)),
    )
    lid = lid_asset.build(lid_name, lid_params, lid_pose, rng)
    return PotOnHob(body, asset, inside, lid)


# --- the items and their roles ----------------------------------------------------------
KITCHEN_FOODS = sorted(k for k, a in FOODS.items() if a.form != "bottle")  # bottles apart


def _items(spec: KitchensSet, kitchen: Kitchen, rng: np.random.Generator) -> list[Item]:
    """2 food items, 1 bottle, 2 medicine boxes (the lid is the kitchen's). For
    pot-to-storage the first food fits under the lid."""
    for _ in range(PLACE_TRIES):
        foods = [FOODS[str(k)] for k in rng.choice(KITCHEN_FOODS, size=2, replace=False)]
        chosen = [*foods, _pick(rng, BOTTLES)]
        chosen += [MEDICINES[str(k)] for k in rng.choice(sorted(MEDICINES), size=2, replace=False)]
        params = [a.sample_params(rng) for a in chosen]
        if spec.name != "pot-to-storage" or _fits_pot(kitchen.pot, chosen[0], params[0], True):
            break
    else:
        raise SamplingFailed(f"no food fits under the {kitchen.pot.asset.label}'s lid")
    stems = [label_stem(a.label) for a in foods] + ["bottle", "medicine", "medicine"]
    return [
        Item(a.build(n, p, Pose(), rng), a, p)
        for a, p, n in zip(chosen, params, item_names(stems), strict=True)
    ]


def _roles(spec: KitchensSet, kitchen: Kitchen, items: list[Item], rng) -> Roles:
    """Where each item starts and the goal, by the set's rule."""
    food1, food2, bottle, med1, med2 = items
    roles = Roles()
    obstacles: list[Item] = []
    match spec.name:
        case "counter-to-storage":
            picked = [(food1, food2, bottle)[int(i)] for i in rng.choice(3, size=2, replace=False)]
            for item in picked:
                roles.starts[item.body.name] = Start("counter")
                target = _fitting_storage(kitchen, item, rng)
                roles.goal.append(
                    Literal(predicate="In", args=(item.body.name, target.region.name))
                )
        case "counter-to-pot":
            if not _fits_pot(kitchen.pot, food1.asset, food1.params, False):
                raise SamplingFailed(f"{food1.body.name} does not fit the pot")
            roles.starts[food1.body.name] = Start("counter")
            roles.goal.append(
                Literal(predicate="In", args=(food1.body.name, kitchen.pot.region.name))
            )
            under_lid = [
                i for i in (food2, med1, med2) if _fits_pot(kitchen.pot, i.asset, i.params, True)
            ]
            if rng.random() < POT_OBJECT_CHANCE and under_lid:
                inside = under_lid[int(rng.integers(len(under_lid)))]
                roles.starts[inside.body.name] = Start("pot")
        case "pot-to-storage":
            roles.starts[food1.body.name] = Start("pot")
            target = _fitting_storage(kitchen, food1, rng)
            roles.goal.append(Literal(predicate="In", args=(food1.body.name, target.region.name)))
        case "counter-to-sink":
            roles.starts[food1.body.name] = Start("counter")
            roles.goal.append(
                Literal(predicate="In", args=(food1.body.name, kitchen.basin.region.name))
            )
            obstacles = [food2, bottle, med1, med2]
            chosen = rng.choice(len(obstacles), size=SINK_OBJECTS, replace=False)
            for i in sorted(int(k) for k in chosen):
                roles.starts[obstacles[i].body.name] = Start("sink")
        case "sink-to-storage":
            roles.starts[food1.body.name] = Start("sink")
            target = _fitting_storage(kitchen, food1, rng)
            roles.goal.append(Literal(predicate="In", args=(food1.body.name, target.region.name)))
            obstacles = [food2, bottle, med1, med2]
            chosen = rng.choice(len(obstacles), size=SINK_OBJECTS - 1, replace=False)
            for i in sorted(int(k) for k in chosen):
                roles.starts[obstacles[i].body.name] = Start("sink")
        case _:
            raise ValueError(f"unknown Kitchens set {spec.name!r}")
    # Everything else on a counter or in a storage space it fits.
    for item in items:
        if item.body.name in roles.starts:
            continue
        fitting = [s for s in kitchen.storage if _level_for(s, item) is not None]
        if fitting and rng.random() < 0.4:
            roles.starts[item.body.name] = Start(
                "storage", fitting[int(rng.integers(len(fitting)))]
            )
        else:
            roles.starts[item.body.name] = Start("counter")
    return roles


def _fitting_storage(kitchen: Kitchen, item: Item, rng) -> Storage:
    """A storage space the item fits (a level tall enough, within reach, wide enough)."""
    fitting = [s for s in kitchen.storage if _level_for(s, item) is not None]
    if not fitting:
        raise SamplingFailed(f"no storage space fits {item.body.name}")
    return fitting[int(rng.integers(len(fitting)))]


def _levels(storage: Storage, item: Item) -> list[tuple[float, float]]:
    """The levels of a storage space an item fits on and can be reached at."""
    height = item.asset.height(item.params)
    return [
        (z, free)
        for z, free in storage.asset.levels(storage.body.asset.params)
        if free > height + 0.02 and MIN_LEVEL_Z <= storage.body.pose.z + z <= MAX_LEVEL_Z
    ]


def _level_for(storage: Storage, item: Item) -> tuple[float, float, float, float] | None:
    """(x_lo, x_hi, half y) of where the item may stand in the space's frame, if it fits."""
    if not _levels(storage, item):
        return None
    p = storage.body.asset.params
    radius = item.asset.footprint_radius(item.params) + FIT_MARGIN
    x_lo = max(-p["depth"] / 2 + WALL + radius, p["depth"] / 2 - SPACE_REACH_BAND)
    x_hi = p["depth"] / 2 - radius - 0.01
    # A side grasp needs room for the hand between the item and the side walls.
    hy = p["width"] / 2 - WALL - max(radius, HAND_HALF_WIDTH)
    if x_lo >= x_hi or hy <= 0:
        return None
    return (x_lo, x_hi, -hy, hy)


def _fits_pot(pot: PotOnHob, asset: ItemAsset, params: dict, under_lid: bool) -> bool:
    """Whether an item stands inside the pot's wall where a hand from above can put it in,
    or (`under_lid`) below its rim where a hand from above can take it out."""
    p = pot.body.asset.params
    if asset.footprint_radius(params) + FIT_MARGIN > p["radius"]:
        return False
    height = asset.height(params)
    palm = height - TOP_GRIP_DEPTH + PALM_DEPTH
    if under_lid:
        return p["depth"] <= palm and height < p["depth"] - 0.005
    return p["radius"] >= HAND_IN_POT or palm >= p["depth"] - HAND_DIP


# --- the initial state ------------------------------------------------------------------
def _settle(
    world: World, scene: Scene, kitchen: Kitchen, items: list[Item], roles: Roles, rng
) -> Scene:
    """Resample doors, item poses and the robot until nothing interpenetrates."""
    movable = {i.body.name for i in items} | {kitchen.pot.lid.name}
    static = [
        pair
        for pair in world.collisions()
        if not any(n.split("::")[0] in movable | {"robot"} for n in pair)
    ]
    if static:
        raise SamplingFailed(f"the kitchen's furniture collides: {static[:3]}")
    doors = [
        (f"{body.name}::{link.name}", link.joint.upper)
        for body in scene.bodies
        for link in body.doors
    ]
    seen: Counter[tuple[str, str]] = Counter()
    lid = kitchen.pot.lid
    goal_bodies = {lit.args[1].partition("::")[0] for lit in roles.goal}
    for _ in range(MAX_ATTEMPTS):
        angles = {
            door: 0.0 if rng.random() < 0.5 else uniform(rng, (0.0, OPEN_FRACTION * upper))
            for door, upper in doors
        }
        poses = _item_poses(kitchen, items, roles, rng)
        base = (
            uniform(rng, (-1.3, -0.65)),
            uniform(rng, (kitchen.row[0] + 0.3, kitchen.row[1] - 0.3)),
            uniform(rng, (-math.pi / 3, math.pi / 3)),
        )
        if poses is None:
            seen[("items", "no room in their regions")] += 1
            continue
        for door, angle in angles.items():
            world.set_door(door, angle)
        for name, pose in poses.items():
            world.set_pose(name, pose)
        world.set_pose(lid.name, lid.pose)
        world.robot.set_base(*base)
        collisions = world.collisions()
        if not collisions:
            collisions = _swings_blocked(world, angles, doors, goal_bodies)
        if not collisions:
            return with_state(scene, angles, poses, base)
        seen.update(collisions)
    worst = ", ".join(f"{a}-{b} ({n}x)" for (a, b), n in seen.most_common(3))
    raise SamplingFailed(
        f"no collision-free initial state in {MAX_ATTEMPTS} attempts (most frequent: {worst})"
    )


def _swings_blocked(
    world: World, angles: dict[str, float], doors: list[tuple[str, float]], bodies: set[str]
) -> list[tuple[str, str]]:
    """The doors of `bodies` (the goal regions') that no pull can open, each with what it
    meets: a pull opens a door at least to `door_arcs.opening_floor`, and the action set has
    no push, so a door whose swing there meets a neighbour's open door (or anything else
    standing) leaves its space shut for good. Checked in steps of SWING_STEP."""
    blocked = []
    for door, upper in doors:
        if door.partition("::")[0] not in bodies:
            continue
        start = angles[door]
        end = opening_floor(start, upper)
        steps = max(1, math.ceil((end - start) / SWING_STEP))
        for angle in np.linspace(start, end, steps + 1)[1:]:
            world.set_door(door, float(angle))
            hit = next(world.door_hits(door, BLOCKING_DEPTH), None)
            if hit is not None:
                blocked.append((door, hit))
                break
        world.set_door(door, start)
    return blocked


@dataclass
class _Occupied:
    """Discs already taken in each region (world x, y, radius), to place items apart."""

    discs: dict[str, list[tuple[float, float, float]]] = field(default_factory=dict)

    def free(self, region: str, pose: Pose, radius: float) -> bool:
        return all(
            math.hypot(pose.x - x, pose.y - y) > radius + r
            for x, y, r in self.discs.get(region, [])
        )

    def take(self, region: str, pose: Pose, radius: float) -> None:
        self.discs.setdefault(region, []).append((pose.x, pose.y, radius))


def _item_poses(kitchen: Kitchen, items: list[Item], roles: Roles, rng) -> dict[str, Pose] | None:
    occupied = _Occupied()
    pot = kitchen.pot
    cooktop = next(r.name for b, r in kitchen.counters if b.asset.params.get("cooktop"))
    occupied.take(cooktop, pot.body.pose, pot.asset.footprint_radius(pot.body.asset.params))
    poses: dict[str, Pose] = {}
    for item in items:
        start = roles.starts[item.body.name]
        radius = item.asset.footprint_radius(item.params) + FIT_MARGIN / 2
        for _ in range(PLACE_TRIES):
            region, pose = _sample_start(kitchen, item, start, rng)
            if pose is not None and occupied.free(region, pose, radius):
                occupied.take(region, pose, radius)
                poses[item.body.name] = rounded(pose)
                break
        else:
            return None
    return poses


def _sample_start(kitchen: Kitchen, item: Item, start: Start, rng) -> tuple[str, Pose | None]:
    radius = item.asset.footprint_radius(item.params) + FIT_MARGIN
    yaw = uniform(rng, (-math.pi, math.pi))
    match start.kind:
        case "counter":
            body, top = kitchen.counters[int(rng.integers(len(kitchen.counters)))]
            hx, hy = top.half_extents[0] - radius, top.half_extents[1] - radius
            if hx <= 0 or hy <= 0:
                return top.name, None
            # Items stand near the front edge (+x in the slab's frame), within reach.
            local = Pose(
                x=uniform(rng, (max(-hx, hx - COUNTER_REACH_BAND), hx)),
                y=uniform(rng, (-hy, hy)),
                z=top.box_pose.z + LIFT,
                yaw=yaw,
            )
            return top.name, body.pose.compose(local)
        case "storage":
            storage = start.storage
            assert storage is not None
            x_lo, x_hi, y_lo, y_hi = _level_for(storage, item)
            levels = _levels(storage, item)
            z, _ = levels[int(rng.integers(len(levels)))]
            local = Pose(
                x=uniform(rng, (x_lo, x_hi)), y=uniform(rng, (y_lo, y_hi)), z=z + LIFT, yaw=yaw
            )
            return storage.region.name, storage.body.pose.compose(local)
        case "sink":
            basin = kitchen.basin
            hx, hy, hz = basin.region.half_extents
            hx, hy = hx - radius, hy - radius
            if hx <= 0 or hy <= 0:
                return basin.region.name, None
            local = Pose(
                x=uniform(rng, (-hx, hx)),
                y=uniform(rng, (-hy, hy)),
                z=basin.region.box_pose.z - hz + LIFT,
                yaw=yaw,
            )
            return basin.region.name, basin.body.pose.compose(local)
        case "pot":
            pot = kitchen.pot
            room = pot.body.asset.params["radius"] - radius
            if room < 0:
                return pot.region.name, None
            r, angle = room * math.sqrt(rng.random()), rng.uniform(-math.pi, math.pi)
            hz = pot.region.half_extents[2]
            local = Pose(
                x=r * math.cos(angle),
                y=r * math.sin(angle),
                z=pot.region.box_pose.z - hz + LIFT,
                yaw=yaw,
            )
            return pot.region.name, pot.body.pose.compose(local)
    raise ValueError(f"unknown start {start.kind!r}")


__all__ = ["SETS", "Kitchen", "KitchensSet", "build_kitchen", "generate", "row_types"]
