import pytest

from shared.domain.literals import init_literals
from shared.domain.symbolic import ground
from shared.schemas import Action, TaskPlan
from tests.builders import one_fridge_problem


@pytest.fixture
def task():
    return ground(one_fridge_problem())


def test_initial_state(task):
    assert {
        ("handempty",),
        ("at", "tomato1", "table1"),
        ("pullable", "fridge1::door1"),
    } <= task.init
    assert task.goal == {("at", "tomato1", "fridge1::space1")}


def test_applicable_and_apply(task):
    pick = next(
        op
        for op in task.operators
        if op.action
        == Action.parse("pick(tomato1)").model_copy(update={"args": ("tomato1", "table1")})
    )
    assert pick.applicable(task.init)
    after = pick.apply(task.init)
    assert ("holding", "tomato1") in after and ("handempty",) not in after
    assert not pick.applicable(after)


def test_plans_are_simulated(task):
    assert task.solves(TaskPlan.parse("pick(tomato1) place(tomato1, fridge1::space1)"))
    assert task.solves(
        TaskPlan.parse("pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)")
    )
    assert not task.solves(TaskPlan.parse("pick(tomato1) place(tomato1, table1)"))  # put back
    assert not task.solves(TaskPlan.parse("pick(tomato1) pull(fridge1::door1)"))  # hand full


def test_no_action_after_the_goal(task):
    plan = TaskPlan.parse("pick(tomato1) place(tomato1, fridge1::space1) pull(fridge1::door1)")
    with pytest.raises(ValueError, match="step 2"):
        task.run(plan)


def test_a_door_is_pulled_once(task):
    plan = TaskPlan.parse("pull(fridge1::door1) pull(fridge1::door1)")
    with pytest.raises(ValueError, match="step 1"):
        task.run(plan)


def test_fully_open_door_is_not_pullable():
    task = ground(one_fridge_problem(door_angle=2.0))
    assert ("pullable", "fridge1::door1") not in task.init


def test_init_literals_carry_values():
    literals = {str(lit): lit for lit in init_literals(one_fridge_problem(door_angle=0.5))}
    assert "IsJointTo(fridge1::door1, fridge1)" in literals
    assert "IsType(tomato1, @food)" in literals
    assert "Supported(tomato1, table1, p2)" in literals
    angle = literals["AtPosition(fridge1::door1, a0)"].args[1]
    assert angle.values == (0.5,)


def test_door_poses_place_each_shut_panel_where_it_covers_the_front():
    """French doors side by side at one height; a triple layout's top door above the
    two lower ones. Off by default."""
    from services.planner.problems import generate_problem

    plain = init_literals(one_fridge_problem(door_angle=0.5))
    assert not any(lit.predicate == "AtPose" and "::door" in lit.args[0] for lit in plain)
    problem = generate_problem("fridge-to-fridge", 4)  # fridge1 french, fridge2 triple
    layouts = {b.name: b.asset.params["layout"] for b in problem.scene.bodies if b.doors}
    assert layouts == {"fridge1": "french", "fridge2": "triple"}
    panels = {
        lit.args[0]: lit.args[1].values
        for lit in init_literals(problem, door_poses=True)
        if lit.predicate == "AtPose" and "::door" in lit.args[0]
    }
    assert set(panels) == set(problem.scene.door_names())
    width = problem.scene.body("fridge1").asset.params["width"]
    left, right = panels["fridge1::door1"], panels["fridge1::door2"]
    assert left[2] == pytest.approx(right[2])
    assert abs(left[1] - right[1]) == pytest.approx(width / 2, abs=0.01)
    top = panels["fridge2::door3"][2]
    assert top > panels["fridge2::door1"][2] and top > panels["fridge2::door2"][2]


# --- Kitchens: the lid covers the pot (geometrically), a full sink takes nothing more -----
def _kitchen(problem_set: str, seed: int = 3):
    from services.planner.problems import generate_problem

    return generate_problem(problem_set, seed)


def _counter(problem) -> str:
    return next(r.name for r in problem.scene.regions if r.kind == "surface")


def test_the_lid_is_optimistic_as_doors_are():
    """The lid covers the pot, but only geometry says it is in the way of what goes in (the
    refiner's cover check): the plan that reaches into the covered pot is a task plan, as
    is the one that takes the lid off first (seed 3: nothing under the lid). Nothing comes
    out of a covered pot but the lid."""
    problem = _kitchen("counter-to-pot")
    task = ground(problem)
    (food, pot) = problem.goal[0].args
    assert {("covers", "lid1", pot), ("covered", pot)} <= task.init
    assert task.solves(TaskPlan.parse(f"pick({food}) place({food}, {pot})"))
    lid_off = f"pick(lid1) place(lid1, {_counter(problem)}) pick({food}) place({food}, {pot})"
    assert task.solves(TaskPlan.parse(lid_off))
    # the lid is never put back on
    with pytest.raises(ValueError, match="step 1"):
        task.run(TaskPlan.parse(f"pick(lid1) place(lid1, {pot})"))


def test_a_crowded_sink_takes_nothing_more():
    problem = _kitchen("counter-to-sink")
    task = ground(problem)
    food, basin = problem.goal[0].args
    assert ("crowded", basin) in task.init
    in_sink = sorted(f[1] for f in task.init if f[0] == "at" and f[2] == basin)
    assert len(in_sink) == 3
    assert not task.solves(TaskPlan.parse(f"pick({food}) place({food}, {basin})"))
    obstacle, counter = in_sink[0], _counter(problem)
    cleared = f"pick({obstacle}) place({obstacle}, {counter}) pick({food}) place({food}, {basin})"
    assert task.solves(TaskPlan.parse(cleared))


def test_two_object_goals():
    problem = _kitchen("counter-to-storage")
    task = ground(problem)
    (a, ra), (b, rb) = (lit.args for lit in problem.goal)
    assert not task.solves(TaskPlan.parse(f"pick({a}) place({a}, {ra})"))
    assert task.solves(TaskPlan.parse(f"pick({a}) place({a}, {ra}) pick({b}) place({b}, {rb})"))


def test_fridges_keep_their_domain():
    from shared.domain.pddl import domain_path, problem_to_pddl

    fridge = one_fridge_problem()
    assert domain_path(fridge).name == "fridges.pddl"
    assert "(:domain fridges)" in problem_to_pddl(fridge)
    kitchen = _kitchen("counter-to-pot")
    assert domain_path(kitchen).name == "kitchens.pddl"
    assert "(covered pot1__inside)" in problem_to_pddl(kitchen)


def test_what_is_held_from_above_goes_through_no_front():
    problem = _kitchen("sink-to-storage")
    task = ground(problem)
    food, space = problem.goal[0].args
    assert ("in-open", food) in task.init and ("fronted", space) in task.init
    assert not task.solves(TaskPlan.parse(f"pick({food}) place({food}, {space})"))
    counter = _counter(problem)
    regrasp = f"pick({food}) place({food}, {counter}) pick({food}) place({food}, {space})"
    assert task.solves(TaskPlan.parse(regrasp))
    pot = _kitchen("counter-to-pot")
    assert ("top-only", "lid1") in ground(pot).init


def test_an_object_under_the_lid_comes_out_before_the_food_goes_in():
    from services.planner.problems import generate_problem

    problem = generate_problem("counter-to-pot", 1)  # medicine1 under the lid
    task = ground(problem)
    food, pot = problem.goal[0].args
    counter = _counter(problem)
    assert ("crowded", pot) in task.init
    lid_off = f"pick(lid1) place(lid1, {counter}) pick({food}) place({food}, {pot})"
    assert not task.solves(TaskPlan.parse(lid_off))
    emptied = lid_off.replace(
        f"pick({food})", f"pick(medicine1) place(medicine1, {counter}) pick({food})"
    )
    assert task.solves(TaskPlan.parse(emptied))
    # nothing comes out from under the lid: the lid goes first
    assert not task.solves(
        TaskPlan.parse(
            f"pick(medicine1) place(medicine1, {counter}) pick({food}) place({food}, {pot})"
        )
    )


def test_an_item_picked_out_of_a_basin_is_held_from_above():
    problem = _kitchen("pot-to-storage")
    task = ground(problem)
    food, space = problem.goal[0].args
    basin = next(r.name for r in problem.scene.regions if r.name.endswith("::basin"))
    counter = _counter(problem)
    lid_off = f"pick(lid1) place(lid1, {counter}) pick({food})"
    # put down in the sink and taken out again, it is still held from above
    via_sink = f"{lid_off} place({food}, {basin}) pick({food}) place({food}, {space})"
    assert not task.solves(TaskPlan.parse(via_sink))
    via_counter = f"{lid_off} place({food}, {counter}) pick({food}) place({food}, {space})"
    assert task.solves(TaskPlan.parse(via_counter))


def test_only_the_doors_a_goal_goes_through_are_pullable():
    problem = _kitchen("counter-to-storage")
    task = ground(problem)
    targets = {problem.scene.region(r).body for _, r in (lit.args for lit in problem.goal)}
    pullable = {f[1].split("::")[0] for f in task.init if f[0] == "pullable"}
    assert pullable and pullable <= targets
    assert len(problem.scene.door_names()) > len([f for f in task.init if f[0] == "pullable"])
    # a Fridges problem keeps every door pullable (a one-door fridge, shut)
    fridge = one_fridge_problem()
    assert {f[1] for f in ground(fridge).init if f[0] == "pullable"} == set(
        fridge.scene.door_names()
    )
