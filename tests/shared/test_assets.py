"""The procedural asset families: enough variants, geometry that agrees with what the
assets say of themselves, and nothing that collides with itself once built in PyBullet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shared.assets import (
    BASE_CABINETS,
    BOTTLES,
    COUNTERS,
    DISHWASHERS,
    FRIDGES,
    ITEMS,
    LIDS,
    MEDICINES,
    OVENS,
    POTS,
    SINKS,
    STAPLERS,
    TALL_CABINETS,
    WALL_CABINETS,
)
from shared.assets.counter import Hole
from shared.assets.items import MAX_GRASP_WIDTH
from shared.schemas import AABB, Body, Category, Pose, RobotConfig, Scene
from shared.world import World

BOUNDS = AABB(lower=(-3.0, -3.0, 0.0), upper=(3.0, 3.0, 3.0))
PENETRATION = 1e-3  # as World.collisions: resting contact is not a collision
CARCASSES = {**BASE_CABINETS, **WALL_CABINETS, **TALL_CABINETS, **FRIDGES}


def _world(bodies: list[Body]) -> World:
    return World(
        Scene(bounds=BOUNDS, bodies=bodies, regions=[], robot=RobotConfig(base=(-2.0, 0.0, 0.0))),
        with_robot=False,
    )


def _deepest(world: World, body: str, link_a: int, link_b: int) -> float:
    """The deepest penetration (negative distance) between two links of one body."""
    i = world.body_ids[body]
    points = world.client.getClosestPoints(i, i, 0.01, link_a, link_b)
    return min((p[8] for p in points), default=1.0)


def test_every_family_has_at_least_five_variants_with_stable_ids():
    families = {
        "cabinet": BASE_CABINETS,
        "wallcabinet": WALL_CABINETS,
        "tallcabinet": TALL_CABINETS,
        "sink": SINKS,
        "dishwasher": DISHWASHERS,
        "oven": OVENS,
        "counter": COUNTERS,
        "pot": POTS,
        "lid": LIDS,
        "bottle": BOTTLES,
        "medicine": MEDICINES,
        "stapler": STAPLERS,
    }
    for prefix, family in families.items():
        assert len(family) >= 5, prefix
        assert sorted(family)[0] == f"{prefix}-01"
        assert all(key == asset.id for key, asset in family.items())
    assert {a.n_doors for a in BASE_CABINETS.values()} >= {1, 2}
    assert {a.category for a in {**BOTTLES, **MEDICINES, **LIDS, **STAPLERS}.values()} == {
        Category.BOTTLE,
        Category.MEDICINE,
        Category.LID,
        Category.STAPLER,
    }
    assert all(POTS[f"pot-{k}"].lid_id == f"lid-{k}" for k in ("01", "02", "03", "04", "05"))


# fridge-05's stacked doors, hinged on the same side, have handles 4 mm into each other
# where the doors meet (the lower's near its top, the upper's near its bottom); kept, as
# the Fridges problems must stay byte-identical: the carcass's handle rule is shared.
KNOWN_HANDLE_OVERLAP = pytest.mark.xfail(reason="fridge-05 stacked door handles", strict=True)


@pytest.mark.parametrize(
    "asset_id",
    [
        pytest.param(k, marks=KNOWN_HANDLE_OVERLAP) if k == "fridge-05" else k
        for k in sorted(CARCASSES)
    ],
)
def test_carcass_doors_swing_clear_of_their_carcass_and_each_other(asset_id):
    asset = CARCASSES[asset_id]
    for seed in range(2):
        rng = np.random.default_rng(seed)
        body, space = asset.build("unit1", asset.sample_params(rng), Pose(z=0.5, yaw=math.pi), rng)
        assert space.kind == "space" and len(body.doors) == asset.n_doors
        with _world([body]) as world:
            for fraction in (0.0, 0.5, 1.0):
                for door in body.doors:
                    world.set_door(f"unit1::{door.name}", fraction * door.joint.upper)
                n = len(body.links)
                for a in range(n):
                    assert _deepest(world, "unit1", -1, a) > -PENETRATION, (seed, fraction, a)
                    for b in range(a + 1, n):
                        assert _deepest(world, "unit1", a, b) > -PENETRATION, (seed, fraction, a, b)


@pytest.mark.parametrize("asset_id", sorted(ITEMS))
def test_items_are_as_big_as_they_say_and_graspable(asset_id):
    asset = ITEMS[asset_id]
    for seed in range(3):
        rng = np.random.default_rng(seed)
        params = asset.sample_params(rng)
        body = asset.build("item1", params, Pose(z=1.0), rng)
        assert body.movable and body.category == asset.category
        with _world([body]) as world:
            lo, hi = world.client.getAABB(world.body_ids["item1"])
        assert hi[2] - lo[2] == pytest.approx(asset.height(params), abs=2e-3)
        assert lo[2] == pytest.approx(1.0, abs=2e-3)  # the body frame is its bottom centre
        reach = max(abs(v) for v in (*lo[:2], *hi[:2]))
        assert reach <= asset.footprint_radius(params) + 2e-3
        if asset.category == Category.LID:  # grasped by its knob, from above
            assert 2 * params["knob_r"] <= MAX_GRASP_WIDTH
        else:
            narrow = min(asset.width_across(params, a) for a in np.linspace(0, math.pi, 37))
            assert narrow <= MAX_GRASP_WIDTH


@pytest.mark.parametrize("asset_id", sorted(POTS))
def test_pot_lid_sits_on_the_rim(asset_id):
    pot = POTS[asset_id]
    for seed in range(3):
        rng = np.random.default_rng(seed)
        params = pot.sample_params(rng)
        body, inside = pot.build("pot1", params, Pose(z=0.9), rng)
        lid_params = pot.lid_params(params, rng)
        lid_pose = Pose(z=0.9 + pot.rim_height(params) + 0.001, yaw=0.3)
        lid = LIDS[pot.lid_id].build("lid1", lid_params, lid_pose, rng)
        with _world([body, lid]) as world:
            assert world.collisions() == []
            # Lowered by 5 mm the lid meets the rim: it rests on it, it does not fall in.
            world.set_pose("lid1", Pose(z=lid_pose.z - 0.005, yaw=0.3))
            assert world.collisions() == [("lid1", "pot1")]
        assert inside.half_extents[0] == params["radius"]
        assert inside.box_pose.z + inside.half_extents[2] == pytest.approx(pot.rim_height(params))


@pytest.mark.parametrize("asset_id", sorted(SINKS))
def test_sink_basin_hangs_in_the_counter_hole_without_touching(asset_id):
    """Assembled as the kitchen does: the base at the row's front, the slab over it, the
    basin hung in the slab's hole with its rim at the counter top."""
    sink, counter = SINKS[asset_id], COUNTERS["counter-01"]
    for seed in range(3):
        rng = np.random.default_rng(seed)
        p = sink.sample_params(rng)
        slab = counter.sample_params(rng)
        d, h = p["depth"], p["height"]
        base = sink.build_base("sinkbase1", p, Pose(x=d / 2, yaw=math.pi), rng)
        top = h + 0.001 + slab["thickness"]
        basin, region = sink.build_basin(
            "sink1", p, Pose(x=d / 2 - sink.basin_x(p), z=top - p["bowl"], yaw=math.pi), rng
        )
        cut = sink.hole(p)
        hole = Hole(x=cut.x - slab["overhang"] / 2, half_x=cut.half_x, half_y=cut.half_y)
        slab_params = {**slab, "width": p["width"], "depth": d + slab["overhang"]}
        slab_pose = Pose(x=(d - slab["overhang"]) / 2, z=h + 0.001, yaw=math.pi)
        slab_body, surface = counter.build("counter1", slab_params, slab_pose, rng, hole=hole)
        assert surface is None  # the strips round a basin are no surface
        with _world([base, basin, slab_body]) as world:
            assert world.collisions() == []
        floor = basin.pose.z + region.box_pose.z - region.half_extents[2]
        assert floor < top - 0.1  # the basin's floor lies below the counter


@pytest.mark.parametrize("asset_id", sorted({**DISHWASHERS, **OVENS}))
def test_appliances_are_fixed_fronts_within_their_unit(asset_id):
    asset = {**DISHWASHERS, **OVENS}[asset_id]
    rng = np.random.default_rng(0)
    params = asset.sample_params(rng)
    body = asset.build("unit1", params, Pose(), rng)
    assert body.links == [] and body.category == asset.category
    with _world([body]) as world:
        lo, hi = world.client.getAABB(world.body_ids["unit1"])
    assert hi[1] - lo[1] <= params["width"] + 1e-3 and hi[2] <= params["height"] + 1e-3
    assert hi[0] - params["depth"] / 2 < 0.08  # what stands proud of the front: panel, handle


def test_narrowest_across_finds_the_least_width_inside_a_range_of_directions():
    from shared.assets import ITEMS

    cheese = ITEMS["food-05"]
    params = {"label": "cheese", "x": 0.045, "y": 0.025, "z": 0.015}
    # across its short side (a quarter turn from its x axis) inside the range
    assert cheese.narrowest_across(params, 1.2, 1.9) == pytest.approx(0.05)
    # a range that holds no quarter turn: the least is at one of its ends
    ends = min(cheese.width_across(params, 0.2), cheese.width_across(params, 0.5))
    assert cheese.narrowest_across(params, 0.2, 0.5) == pytest.approx(ends)
    assert cheese.narrowest_across(params, -0.3, 0.3) == pytest.approx(0.09)
