import pytest

from services.planner.problems import PROBLEM_SETS, UnknownProblemSet, generate_problem
from shared.assets import FOODS, FRIDGES, TABLES
from shared.schemas import Problem, RegionKind
from shared.world import World

SEEDS = range(50)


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
    a, b = (generate_problem(s, 3) for s in PROBLEM_SETS)
    assert a.scene != b.scene


@pytest.mark.parametrize("problem_set", PROBLEM_SETS)
def test_initial_states_are_collision_free_and_in_range(problem_set):
    closed = opened = 0
    for seed in SEEDS:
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
    assert closed > 10 and opened > 10  # each door is closed with probability 0.5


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


def test_unknown_problem_set_is_named():
    with pytest.raises(UnknownProblemSet, match=r"'kitchen-sink'.*table-to-fridge"):
        generate_problem("kitchen-sink", 0)
