"""Which shut doors close the part of a space's front a goal item passes."""

from __future__ import annotations

from services.planner.problems import generate_problem
from shared.domain.literals import init_literals
from shared.domain.passages import Span, covering_doors, shut_passages


def test_a_triple_fridges_top_door_covers_only_the_upper_front():
    problem = generate_problem("fridge-to-fridge", 4)  # fridge2: two doors below, one above
    fridge, space = problem.scene.body("fridge2"), problem.scene.region("fridge2::space1")
    floor = space.box_pose.z - space.half_extents[2]
    ceiling = space.box_pose.z + space.half_extents[2]
    assert covering_doors(fridge, space, Span(floor, floor + 0.1)) == [
        "fridge2::door1",
        "fridge2::door2",
    ]
    assert covering_doors(fridge, space, Span(ceiling - 0.05, ceiling)) == ["fridge2::door3"]


def test_shuts_names_the_doors_of_the_spaces_the_goal_item_leaves_and_enters():
    problem = generate_problem("fridge-to-fridge", 4)  # cheese1 from fridge2 into fridge1
    assert [str(g) for g in problem.goal] == ["In(cheese1, fridge1::space1)"]
    pairs = shut_passages(problem)
    assert ("fridge2::door3", "fridge2::space1") not in pairs  # above the cheese
    assert {space for _, space in pairs} == {"fridge1::space1", "fridge2::space1"}
    plain = init_literals(problem, door_poses=True)
    assert not any(lit.predicate == "Shuts" for lit in plain)
    shuts = init_literals(problem, door_poses=True, shuts=True)
    assert [tuple(lit.args) for lit in shuts if lit.predicate == "Shuts"] == pairs
    assert shuts[: len(plain)] == plain  # added after every other literal
