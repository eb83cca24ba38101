"""Planning the Kitchens sets: each set's shortest plan fails for the reason the set
promises (the lid, found by the cover check; the crowded sink and an item held from above,
symbolically; shut doors, by the opening check), and golden
problems, one per set, whose feasible plan the refiner refines and the validator accepts
while their blocked plan fails."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.batch_sorted import validated
from services.planner.problems import KITCHENS_SETS, generate_problem
from services.planner.refinement.covered import covered_opening
from services.planner.refinement.opening import shut_opening
from services.planner.refinement.place import placement
from services.planner.refinement.refiner import SPACE_APPROACH, Refiner
from services.planner.validator import validate
from shared.domain.symbolic import ground
from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptStatus, Sampler
from shared.schemas.solution import PlanAttempt
from shared.world import World
from tests.generated import generated

SEEDS = range(10)
_generate = generated  # each (set, seed) generated once per test process


def _naive(problem) -> TaskPlan:
    """Pick each goal item and place it at its target, nothing else."""
    text = " ".join(f"pick({o}) place({o}, {r})" for o, r in (lit.args for lit in problem.goal))
    return TaskPlan.parse(text)


@pytest.mark.parametrize(
    ("problem_set", "cause"),
    [
        ("counter-to-sink", "crowded"),
        ("sink-to-storage", "in-open"),
    ],
)
def test_the_shortest_plan_is_blocked_by_the_sets_cause(problem_set, cause):
    for seed in SEEDS:
        problem = _generate(problem_set, seed)
        task = ground(problem)
        assert not task.solves(_naive(problem)), seed
        assert any(f[0] == cause for f in task.init), seed


def _counter(problem) -> str:
    return next(r.name for r in problem.scene.regions if r.kind == "surface")


@pytest.mark.parametrize(
    "problem_set", ["counter-to-pot", pytest.param("pot-to-storage", marks=pytest.mark.slow)]
)
def test_the_lid_blocks_the_pot_geometrically(problem_set):
    """The cover check stops a plan that reaches into the covered pot before sampling,
    naming the lid, and lets the same plan through with the lid taken off first. The
    domain leaves putting into a covered pot to it (optimistic, as doors are); taking out
    of one it refuses itself (nothing but the lid comes out)."""
    for seed in SEEDS:
        problem = _generate(problem_set, seed)
        (food, target), counter = problem.goal[0].args, _counter(problem)
        task = ground(problem)
        if problem_set == "counter-to-pot":
            reach, into = f"pick({food}) place({food}, {target})", 1
            # a task plan when nothing is under the lid (a crowded pot is emptied first)
            empty = not any(f[0] == "at" and f[2] == target for f in task.init)
            assert task.solves(TaskPlan.parse(reach)) == empty, seed
        else:  # out of the pot held from above: a regrasp on a counter before a front
            reach = f"pick({food}) place({food}, {counter}) pick({food}) place({food}, {target})"
            into = 0
            assert not task.solves(TaskPlan.parse(reach)), seed
        lid_off = TaskPlan.parse(f"pick(lid1) place(lid1, {counter}) {reach}")
        if problem_set == "pot-to-storage" or empty:
            assert task.solves(lid_off), seed
        with World(problem.scene) as world:
            shut = covered_opening(world, list(TaskPlan.parse(reach).actions))
            assert shut is not None and (shut.action, shut.parts) == (into, ["lid1"]), seed
            assert shut.check == Sampler.COVER
            assert covered_opening(world, list(lid_off.actions)) is None, seed


def test_obstacles_in_a_sink_do_not_cover_it():
    """Three items standing in a basin leave room above it: the cover check says nothing,
    and a sink's crowding stays the domain's (and the samplers') to find."""
    for seed in SEEDS:
        problem = _generate("counter-to-sink", seed)
        with World(problem.scene) as world:
            assert covered_opening(world, list(_naive(problem).actions)) is None, seed


@pytest.mark.parametrize(
    "problem_set",
    [
        "counter-to-storage",
        pytest.param("pot-to-storage", marks=pytest.mark.slow),
        pytest.param("sink-to-storage", marks=pytest.mark.slow),
    ],
)
def test_storage_targets_are_shut_by_their_doors_often(problem_set):
    """Before any sampling, the opening check finds the target's doors shutting the way for
    the goal item (held from the side) in a good share of the problems."""
    seeds = range(20)  # a door is shut with probability 0.5: 10 seeds would be noisy
    shut = 0
    for seed in seeds:
        problem = _generate(problem_set, seed)
        targets = {r for _, r in (lit.args for lit in problem.goal)}
        bodies = {problem.scene.region(t).body for t in targets}
        rng = np.random.default_rng(seed)
        with World(problem.scene) as world:
            found = shut_opening(
                world,
                list(_naive(problem).actions),
                lambda o, r, rng=rng, p=problem: placement(p.scene, o, r, rng),
                SPACE_APPROACH,
            )
        if found is not None and any(d.split("::")[0] in bodies for d in found.parts):
            shut += 1
    # The rest are partly open: whether the item gets past is for sampling to find out.
    assert shut >= len(seeds) / 3


def test_every_set_has_a_kitchen_domain():
    from shared.domain.pddl import domain_path

    for problem_set in KITCHENS_SETS:
        assert domain_path(generate_problem(problem_set, 0)).name == "kitchens.pddl"


# --- golden problems: a feasible plan refines and validates, a blocked one fails ----------
GOLDEN = {
    "counter-to-pot": (
        0,
        "pick(lid1) place(lid1, counter3) pick(carton1) place(carton1, pot1::inside)",
        "pick(carton1) place(carton1, pot1::inside)",  # under the lid
    ),
    "counter-to-sink": (
        3,
        "pick(medicine1) place(medicine1, counter2) pick(yogurt1) place(yogurt1, sink1::basin)",
        # the obstacle, taken out from above, cannot go in through the cabinet's front
        "pick(medicine1) place(medicine1, cabinet2::space1) pick(yogurt1) place(yogurt1, sink1::basin)",
    ),
    "counter-to-storage": (
        4,
        "pull(cabinet3::door1) pick(pepper1) place(pepper1, cabinet3::space1) "
        "pull(cabinet2::door1) pick(bottle1) place(bottle1, cabinet2::space1)",
        "pick(pepper1) place(pepper1, cabinet3::space1) "
        "pick(bottle1) place(bottle1, cabinet2::space1)",  # cabinet2 shut
    ),
    "pot-to-storage": (
        3,
        "pick(lid1) place(lid1, counter3) pick(cheese1) place(cheese1, counter5) "
        "pull(cabinet2::door1) pick(cheese1) place(cheese1, cabinet2::space1)",
        # taken out of the pot from above, it cannot go in through the cabinet's front
        "pick(lid1) place(lid1, counter3) pick(cheese1) place(cheese1, cabinet2::space1)",
    ),
    "sink-to-storage": (
        3,
        "pick(carton1) place(carton1, counter4) pull(cabinet4::door2) "
        "pick(carton1) place(carton1, cabinet4::space1)",
        "pick(carton1) place(carton1, cabinet4::space1)",  # held from above, out of the sink
    ),
    # the unseen category: a stapler, taken end-on out of one fridge into the other
    "fridge-to-fridge-stapler": (
        0,
        "pull(fridge2::door2) pull(fridge1::door1) pull(fridge2::door1) "
        "pick(stapler1) place(stapler1, fridge2::space1)",
        "pick(stapler1) place(stapler1, fridge2::space1)",  # both fridges shut
    ),
}
# Blocked by geometry alone, found before sampling: shut doors, the lid on the pot.
GEOMETRY_ONLY = ("counter-to-pot", "counter-to-storage", "fridge-to-fridge-stapler")


def _solution(problem, result):
    record = PlanAttempt(
        plan=result.plan.skeleton, score=1.0, status=result.status, seconds=result.seconds
    )
    return validated(problem, "baseline", result, record)


@pytest.mark.slow
@pytest.mark.parametrize("problem_set", sorted(GOLDEN))
def test_golden_feasible_plan_refines_and_validates(problem_set):
    seed, feasible, _ = GOLDEN[problem_set]
    problem = generate_problem(problem_set, seed)
    assert ground(problem).solves(TaskPlan.parse(feasible))
    with Refiner(problem) as refiner:
        result = refiner.refine(TaskPlan.parse(feasible))
    assert result.status == AttemptStatus.SUCCESS, result
    solution = _solution(problem, result)
    assert solution is not None
    validate(solution)


@pytest.mark.slow
@pytest.mark.parametrize("problem_set", sorted(GOLDEN))
def test_golden_blocked_plan_fails(problem_set):
    seed, _, blocked = GOLDEN[problem_set]
    problem = generate_problem(problem_set, seed)
    with Refiner(problem) as refiner:
        result = refiner.refine(TaskPlan.parse(blocked))
    assert result.status != AttemptStatus.SUCCESS
    if problem_set in GEOMETRY_ONLY:  # doors and the lid stay optimistic: geometry refuses it
        assert result.status == AttemptStatus.PRECHECK
        assert ground(problem).solves(TaskPlan.parse(blocked))
    else:  # the domain refuses it too: an item held from above through a front
        assert not ground(problem).solves(TaskPlan.parse(blocked))
