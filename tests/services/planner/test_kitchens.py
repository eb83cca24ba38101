"""The Kitchens problem sets: deterministic, collision-free scenes whose goals fail on
purpose in the way each set promises (read off the scene: refinement for these sets
comes later)."""

from __future__ import annotations

import itertools
import math
from collections import Counter

import numpy as np
import pytest

from services.planner.problems import KITCHENS_SETS, PROBLEM_SETS, generate_problem
from services.planner.problems.kitchens import (
    MAX_LEVEL_Z,
    MIN_LEVEL_Z,
    OPEN_FRACTION,
    START,
    TRANSITIONS,
    UNIT_TYPES,
    build_kitchen,
    row_types,
)
from shared.assets import BASE_CABINETS, FRIDGES, ITEMS, TALL_CABINETS, WALL_CABINETS
from shared.domain.relations import locate
from shared.schemas import Category, Problem, RegionKind
from shared.world import World
from tests.generated import generated

SEEDS = range(30)
STORAGE_SETS = ("counter-to-storage", "pot-to-storage", "sink-to-storage")
LIFT = 0.001
CARCASSES = {**BASE_CABINETS, **WALL_CABINETS, **TALL_CABINETS, **FRIDGES}


problem = generated  # each (set, seed) generated once per test process


def split_seeds(fast: int = 10):
    """The first `fast` of SEEDS in `make test`, the rest with the slow tests: the checks
    are the same, and counts over the seeds are asked as shares of them."""
    return pytest.mark.parametrize(
        "seeds",
        [
            pytest.param(SEEDS[:fast], id=f"first-{fast}"),
            pytest.param(SEEDS[fast:], id="the-rest", marks=pytest.mark.slow),
        ],
    )


def in_region(p: Problem, region_name: str) -> list[str]:
    return [
        m for m in p.scene.movable_names() if (r := locate(p.scene, m)) and r.name == region_name
    ]


def basin_name(p: Problem) -> str:
    return next(r.name for r in p.scene.regions if p.scene.body(r.body).category == Category.SINK)


def pot_region(p: Problem):
    return next(r for r in p.scene.regions if p.scene.body(r.body).category == Category.POT)


def test_the_sets_are_registered():
    assert set(KITCHENS_SETS) == {
        "counter-to-storage",
        "counter-to-pot",
        "pot-to-storage",
        "counter-to-sink",
        "sink-to-storage",
    }
    assert set(KITCHENS_SETS) < set(PROBLEM_SETS) and "fridge-to-fridge-stapler" in PROBLEM_SETS


@pytest.mark.parametrize("problem_set", KITCHENS_SETS)
@pytest.mark.parametrize(
    "seeds",
    [pytest.param((0, 100000), id="fast"), pytest.param((5,), id="5", marks=pytest.mark.slow)],
)
def test_same_seed_same_problem(problem_set, seeds):
    for seed in seeds:
        a = generate_problem(problem_set, seed).model_dump_json()
        assert generate_problem(problem_set, seed).model_dump_json() == a
        assert generate_problem(problem_set, seed + 1).model_dump_json() != a


def test_rows_come_from_the_markov_chain():
    assert set(START) == set(TRANSITIONS) == set(UNIT_TYPES)
    rng = np.random.default_rng(0)
    for _ in range(200):
        kinds = row_types(rng)
        count = Counter(kinds)
        assert count["sink"] == 1 and count["oven"] == 1 and len(kinds) in (5, 6)
        assert "tall" not in kinds[1:-1]
        assert START[kinds[0]] > 0
        assert all(TRANSITIONS[a].get(b, 0) > 0 for a, b in itertools.pairwise(kinds))


def test_kitchens_differ_and_use_every_unit_type():
    kinds, assets = Counter(), Counter()
    for seed in range(40):
        kitchen = build_kitchen(np.random.default_rng(seed))
        for body in kitchen.bodies:
            kinds[body.category] += 1
            assets[body.asset.id.split("-")[0]] += 1
    for category in (Category.CABINET, Category.COUNTER, Category.SINK, Category.POT):
        assert kinds[category] > 0
    assert kinds[Category.DISHWASHER] and kinds[Category.OVEN] and kinds[Category.FRIDGE]
    for family in ("cabinet", "wallcabinet", "tallcabinet", "sink", "dishwasher", "oven"):
        assert assets[family] > 0, family


@split_seeds(fast=8)
@pytest.mark.parametrize("problem_set", KITCHENS_SETS)
def test_scenes_are_collision_free_with_the_robot_in_front_of_the_row(problem_set, seeds):
    closed = opened = 0
    for seed in seeds:
        # Rebuilt from JSON in a fresh world: independent of the generator's own check.
        p = Problem.model_validate_json(problem(problem_set, seed).model_dump_json())
        scene = p.scene
        with World(scene) as world:
            assert world.collisions() == [], f"seed {seed}"
        x, y, _ = scene.robot.base
        row = [b.pose.y for b in scene.bodies if not b.movable]
        assert x < -0.5 and min(row) - 0.5 < y < max(row) + 0.5  # the fronts are at x = 0
        movables = [scene.body(n) for n in scene.movable_names()]
        assert len(movables) <= 6
        assert Counter(b.category for b in movables) == {
            Category.FOOD: 2,
            Category.BOTTLE: 1,
            Category.MEDICINE: 2,
            Category.LID: 1,
        }
        for body in scene.bodies:
            for door in body.doors:
                assert door.joint.position <= OPEN_FRACTION * door.joint.upper + 1e-9
                closed += door.joint.position == 0.0
                opened += door.joint.position > 0.0
        # every cabinet and fridge interior is a storage space; counter tops are surfaces
        spaces = {r.body for r in scene.regions if r.kind == RegionKind.SPACE}
        carcasses = {b.name for b in scene.bodies if b.doors}
        assert carcasses <= spaces
        assert all(
            scene.body(r.body).category == Category.COUNTER
            for r in scene.regions
            if r.kind == RegionKind.SURFACE
        )
    # each door is closed with probability 0.5
    assert min(closed, opened) > (closed + opened) / 4


@split_seeds()
@pytest.mark.parametrize("problem_set", STORAGE_SETS)
def test_storage_goals_have_their_doors_shut_or_partly_open(problem_set, seeds):
    shut = partly = 0
    for seed in seeds:
        p = problem(problem_set, seed)
        for literal in p.goal:
            region = p.scene.region(literal.args[1])
            body = p.scene.body(region.body)
            assert body.category in (Category.CABINET, Category.FRIDGE) and body.doors
            for door in body.doors:
                assert door.joint.position <= OPEN_FRACTION * door.joint.upper + 1e-9
                shut += door.joint.position == 0.0
                partly += door.joint.position > 0.0
    assert min(shut, partly) > (shut + partly) / 5  # doors of both kinds


@split_seeds()
@pytest.mark.parametrize("problem_set", ["counter-to-pot", "pot-to-storage"])
def test_pot_goals_have_the_lid_on(problem_set, seeds):
    with_object = 0
    for seed in seeds:
        p = problem(problem_set, seed)
        inside = pot_region(p)
        pot = p.scene.body(inside.body)
        lid = next(b for b in p.scene.bodies if b.category == Category.LID)
        rim = pot.pose.z + inside.box_pose.z + inside.half_extents[2]
        assert math.hypot(lid.pose.x - pot.pose.x, lid.pose.y - pot.pose.y) < 1e-3
        assert lid.pose.z == pytest.approx(rim + LIFT, abs=1e-3)
        assert lid.asset.params["r"] > pot.asset.params["radius"] + pot.asset.params["wall"]
        held = in_region(p, inside.name)
        item = p.goal[0].args[0]
        if problem_set == "pot-to-storage":
            assert held == [item]
        else:
            assert item not in held and len(held) <= 1
            with_object += len(held)
        for name in held:  # under the lid: below the rim
            body = p.scene.body(name)
            height = ITEMS[body.asset.id].height(body.asset.params)
            assert body.pose.z + height < rim
    if problem_set == "counter-to-pot":
        # sometimes an object inside: as before the split, over a sixth and under five
        # sixths of the problems (5 < n < 25 of 30)
        assert len(seeds) / 6 < with_object < 5 * len(seeds) / 6


@split_seeds()
@pytest.mark.parametrize("problem_set", ["counter-to-sink", "sink-to-storage"])
def test_sink_goals_have_obstacles_in_the_sink(problem_set, seeds):
    for seed in seeds:
        p = problem(problem_set, seed)
        held = in_region(p, basin_name(p))
        item = p.goal[0].args[0]
        assert len(held) > 2, f"seed {seed}"  # obstacles until it holds more than two
        if problem_set == "counter-to-sink":
            assert p.goal[0].args[1] == basin_name(p)
            assert locate(p.scene, item).kind == RegionKind.SURFACE and item not in held
        else:
            assert item in held


@split_seeds()
@pytest.mark.parametrize("problem_set", KITCHENS_SETS)
def test_items_in_storage_stand_within_reach(problem_set, seeds):
    """Every item that starts in a cabinet or a mini fridge stands on a level the hand
    reaches: never on the floor."""
    for seed in seeds:
        p = problem(problem_set, seed)
        for body in map(p.scene.body, p.scene.movable_names()):
            region = locate(p.scene, body.name, body.pose)
            if region is not None and region.kind == RegionKind.SPACE:
                owner = p.scene.body(region.body)
                if owner.category in (Category.CABINET, Category.FRIDGE):
                    assert MIN_LEVEL_Z - 0.01 <= body.pose.z <= MAX_LEVEL_Z + 0.01, (seed, body)


@split_seeds()
@pytest.mark.parametrize("problem_set", KITCHENS_SETS)
def test_goal_items_fit_their_target(problem_set, seeds):
    for seed in seeds:
        p = problem(problem_set, seed)
        for literal in p.goal:
            body = p.scene.body(literal.args[0])
            region = p.scene.region(literal.args[1])
            asset = ITEMS[body.asset.id]
            assert body.category in (Category.FOOD, Category.BOTTLE)
            radius = asset.footprint_radius(body.asset.params)
            assert radius < min(region.half_extents[:2]), f"seed {seed}"
            owner = p.scene.body(region.body)
            if owner.category in (Category.CABINET, Category.FRIDGE):
                carcass = CARCASSES[owner.asset.id]
                height = asset.height(body.asset.params)
                levels = carcass.levels(owner.asset.params)
                assert any(free > height for _, free in levels), f"seed {seed}"
                # ... on a level the hand reaches (not a cabinet's or mini fridge's floor)
                assert any(
                    free > height and MIN_LEVEL_Z <= owner.pose.z + z <= MAX_LEVEL_Z
                    for z, free in levels
                ), f"seed {seed}"
        if problem_set == "counter-to-storage":
            assert len(p.goal) == 2


@split_seeds()
def test_places_into_storage_draw_only_levels_the_hand_reaches(seeds):
    """The place sampler draws no level under `MIN_LEVEL_Z` (sink-to-storage seed 23's mini
    fridge has levels at 2 and 30 cm: only the upper one is drawn), and a placement onto a
    reachable level is still found wherever the goal's target has one."""
    from services.planner.refinement.place import placement

    floors = 0
    for seed in seeds:
        p = problem("sink-to-storage", seed)
        item, target = p.goal[0].args
        owner = p.scene.body(p.scene.region(target).body)
        low = [z for z, _ in CARCASSES[owner.asset.id].levels(owner.asset.params)]
        floors += any(owner.pose.z + z < MIN_LEVEL_Z for z in low)
        rng = np.random.default_rng(seed)
        draws = [placement(p.scene, item, target, rng) for _ in range(20)]
        assert all(d is not None and d[2] >= MIN_LEVEL_Z for d in draws), seed
    assert floors  # some targets do have an unreachable floor level


def test_cli_generates_every_kitchens_set(tmp_path):
    from services.cli.main import main as pigi

    for problem_set in [*KITCHENS_SETS, "fridge-to-fridge-stapler"]:
        out = tmp_path / f"{problem_set}.json"
        args = ["generate-problem", "--problem-set", problem_set, "--seed", "3", "--out", str(out)]
        assert pigi(args) == 0
        assert Problem.model_validate_json(out.read_text()).problem_set == problem_set


def test_job_api_accepts_the_new_sets(redis_url):
    from fastapi.testclient import TestClient

    from services.planner.api import create_app
    from services.planner.api.settings import Settings

    client = TestClient(create_app(Settings(redis_url=redis_url, queue="t-kitchens")))
    for problem_set in ("counter-to-pot", "fridge-to-fridge-stapler"):
        r = client.post("/v1/jobs", json={"problem_set": problem_set, "seed": 1})
        assert r.status_code == 202, r.text


@pytest.mark.parametrize("problem_set", ["counter-to-pot", "pot-to-storage"])
def test_what_goes_into_or_out_of_a_pot_the_hand_reaches_from_above(problem_set):
    """An item the plan takes out of the pot (from under its lid) stands with its top so
    near the rim that the palm, above the grip, stays above it: the hand is wider than any
    pot is inside. A goal food put in goes no deeper into a pot narrower than the hand
    than HAND_DIP. No problem asks for the impossible, a pill box on the floor of a deep
    stock pot."""
    from services.planner.problems.kitchens import HAND_DIP, HAND_IN_POT, TOP_GRIP_DEPTH
    from shared.world.robot import PALM_DEPTH

    taken_out = 0
    for seed in range(20):
        p = problem(problem_set, seed)
        pot = next(b for b in p.scene.bodies if b.category == Category.POT)
        radius, depth = pot.asset.params["radius"], pot.asset.params["depth"]
        located = {n: locate(p.scene, n) for n in p.scene.movable_names()}
        inside = {
            n for n, r in located.items() if r is not None and r.name == f"{pot.name}::inside"
        }
        for name in {p.goal[0].args[0]} | inside:
            body = p.scene.body(name)
            height = ITEMS[body.asset.id].height(body.asset.params)
            palm = height - TOP_GRIP_DEPTH + PALM_DEPTH
            if name in inside:
                taken_out += 1
                assert palm >= depth > height, (seed, name)
            else:
                assert radius >= HAND_IN_POT or palm >= depth - HAND_DIP, (seed, name)
    assert taken_out >= 4  # the rule leaves items under lids


@pytest.mark.parametrize(
    ("problem_set", "blocked_before"), [("counter-to-storage", 19), ("sink-to-storage", 20)]
)
def test_every_door_of_a_goal_cabinet_can_swing_open(problem_set, blocked_before):
    """A pull opens a door at least to `opening_floor` and nothing pushes one shut, so a
    goal cabinet's door whose swing meets a neighbour's open door would leave its space
    shut for good: the generator draws again (`blocked_before`: a seed whose problem was
    generated so before, and unsolved)."""
    from services.planner.refinement.pull import BLOCKING_DEPTH
    from shared.domain.door_arcs import opening_floor

    for seed in [*range(6), blocked_before]:
        p = problem(problem_set, seed)
        goal_bodies = {lit.args[1].partition("::")[0] for lit in p.goal}
        with World(p.scene) as world:
            for body in (b for b in p.scene.bodies if b.name in goal_bodies):
                for link in body.doors:
                    door, start = f"{body.name}::{link.name}", link.joint.position
                    end = opening_floor(start, link.joint.upper)
                    for angle in np.linspace(start, end, 12):
                        world.set_door(door, float(angle))
                        hits = set(world.door_hits(door, BLOCKING_DEPTH))
                        assert not hits, (seed, door, angle, hits)


def test_a_goal_space_no_pull_can_open_is_found():
    """The generator's last check (`openable.py`): a goal space its door shuts is openable
    when the door's pull refines, and not when no pull can (here: no draws at all); a
    space its door leaves open needs no pull."""
    from services.planner.problems.openable import unopenable_goal
    from services.planner.refinement.budget import Budget
    from tests.builders import one_fridge_problem

    shut, no_draws = one_fridge_problem(door_angle=0.0), Budget(attempts=0)
    assert unopenable_goal(shut) is None
    assert unopenable_goal(shut, budget=no_draws) == "fridge1::space1"
    assert unopenable_goal(one_fridge_problem(door_angle=2.0), budget=no_draws) is None
