import hashlib
import itertools

import pytest

from services.planner.problems import (
    FRIDGES_SETS,
    PROBLEM_SETS,
    UnknownProblemSet,
    generate_problem,
)
from shared.assets import FOODS, FRIDGES, STAPLERS, TABLES
from shared.schemas import Category, Problem, RegionKind
from shared.world import World

SEEDS = range(50)

# sha256 of generate_problem(set, seed).model_dump_json() at 65a0538, before the Kitchens:
# the Fridges generators must keep every problem (and so every dataset) as it was.
FRIDGES_DIGESTS = {
    ("table-to-fridge", 0): "0f1c04e4cb8976d5f1d4b9136fbdc11af4d380e5b86f50bd270366caa8652c34",
    ("table-to-fridge", 7): "249a8cca529567bb897c0cef901a2c20c303094a352fb268f49e003ef9f272ef",
    ("table-to-fridge", 42): "f3f4184eed581c9703d760eb40ab4ca0be0e8f69021a0435c53b707f1e805c02",
    ("table-to-fridge", 100000): "82431bf131f014b4146f0fe55250bf20dfcbd764d052dd2ef3f4114535a2811e",
    ("fridge-to-fridge", 1): "ac15e3d65eda5fecbf52f804c838acfab9eccd378d420e80a9b2e4e5c823aad8",
    ("fridge-to-fridge", 7): "84347d56ffd6cde84a65a8ca7a9f39cbc86c2cc97853391467ea46d328734f9a",
    ("fridge-to-fridge", 42): "1c8c216878050e1016cee3cf8c4dbf32bd663581aba20869ccc9d6ef5f883d64",
    (
        "fridge-to-fridge",
        100003,
    ): "ff4636ae724b009d34f0990cb018cd7fd1ad9408a5de4d3db295cde08a1fb8c0",
}


@pytest.mark.parametrize(("problem_set", "seed"), sorted(FRIDGES_DIGESTS))
def test_fridges_problems_are_unchanged(problem_set, seed):
    text = generate_problem(problem_set, seed).model_dump_json()
    assert hashlib.sha256(text.encode()).hexdigest() == FRIDGES_DIGESTS[(problem_set, seed)]


def test_asset_library_has_stable_ids():
    assert len(FRIDGES) >= 7 and len(FOODS) >= 9 and len(TABLES) >= 11
    assert sorted(FRIDGES)[:2] == ["fridge-01", "fridge-02"]
    assert {a.n_doors for a in FRIDGES.values()} == {1, 2, 3}


@pytest.mark.parametrize("problem_set", PROBLEM_SETS)
def test_same_seed_same_json(problem_set):
    a = generate_problem(problem_set, 11).model_dump_json()
    b = generate_problem(problem_set, 11).model_dump_json()
    assert a == b
    assert generate_problem(problem_set, 12).model_dump_json() != a


def test_sets_differ_for_the_same_seed():
    scenes = [generate_problem(s, 3).scene for s in PROBLEM_SETS]
    assert all(a != b for a, b in itertools.combinations(scenes, 2))


@pytest.mark.parametrize(
    "seeds",
    [
        pytest.param(SEEDS[:10], id="first-10"),
        pytest.param(SEEDS[10:], id="the-rest", marks=pytest.mark.slow),
    ],
)
@pytest.mark.parametrize("problem_set", FRIDGES_SETS)
def test_initial_states_are_collision_free_and_in_range(problem_set, seeds):
    closed = opened = 0
    for seed in seeds:
        # Rebuilt from JSON in a fresh world: independent of the generator's own check.
        problem = Problem.model_validate_json(generate_problem(problem_set, seed).model_dump_json())
        scene = problem.scene
        with World(scene) as world:
            assert world.collisions() == [], f"seed {seed}"
        doors = [d for b in scene.bodies for d in b.doors]
        spaces = [r for r in scene.regions if r.kind == RegionKind.SPACE]
        surfaces = [r for r in scene.regions if r.kind == RegionKind.SURFACE]
        assert 1 <= len(doors) <= 5
        assert 1 <= len(scene.movable_names()) <= 2
        assert 1 <= len(surfaces) <= 2 and 1 <= len(spaces) <= 2
        closed += sum(d.joint.position == 0.0 for d in doors)
        opened += sum(d.joint.position > 0.0 for d in doors)
    # each door is closed with probability 0.5
    assert min(closed, opened) > (closed + opened) / 4


def test_fridge_to_fridge_goal_item_starts_in_another_fridge():
    from shared.domain.relations import locate

    for seed in range(10):
        problem = generate_problem("fridge-to-fridge", seed)
        item, target = problem.goal[0].args
        start = locate(problem.scene, item)
        assert start.kind == RegionKind.SPACE and start.name != target


def test_table_to_fridge_goal_item_starts_on_a_table():
    from shared.domain.relations import locate

    for seed in range(10):
        problem = generate_problem("table-to-fridge", seed)
        assert locate(problem.scene, problem.goal[0].args[0]).kind == RegionKind.SURFACE


def test_stapler_set_is_fridge_to_fridge_with_a_stapler_goal():
    from shared.domain.relations import locate

    assert len(STAPLERS) >= 5 and not set(STAPLERS) & set(FOODS)
    for seed in range(10):
        problem = generate_problem("fridge-to-fridge-stapler", seed)
        item, target = problem.goal[0].args
        assert problem.scene.body(item).category == Category.STAPLER
        start = locate(problem.scene, item)
        assert start.kind == RegionKind.SPACE and start.name != target
        others = [n for n in problem.scene.movable_names() if n != item]
        assert all(problem.scene.body(n).category == Category.FOOD for n in others)


def test_unknown_problem_set_is_named():
    with pytest.raises(UnknownProblemSet, match=r"'kitchen-sink'.*table-to-fridge"):
        generate_problem("kitchen-sink", 0)
