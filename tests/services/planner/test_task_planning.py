import pytest

from services.planner.problems import generate_problem
from services.planner.task_planning import canonical, plan_topk
from shared.domain.symbolic import ground
from shared.schemas import TaskPlan
from tests.builders import one_fridge_problem


def test_one_closed_door_gives_both_plans_shortest_first():
    result = plan_topk(one_fridge_problem(door_angle=0.0), k=10)
    skeletons = [p.skeleton for p in result.plans]
    assert skeletons == [
        "pick(tomato1) place(tomato1, fridge1::space1)",
        "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)",
    ]
    assert result.exhausted
    assert result.seconds > 0


@pytest.mark.parametrize("problem_set", ["table-to-fridge", "fridge-to-fridge"])
def test_generated_problems_give_k_distinct_valid_plans(problem_set):
    problem = generate_problem(problem_set, 5)
    result = plan_topk(problem, k=40)
    task = ground(problem)
    skeletons = [p.skeleton for p in result.plans]
    assert len(set(skeletons)) == len(skeletons)
    assert all(task.solves(p) for p in result.plans)
    lengths = [len(p) for p in result.plans]
    assert lengths == sorted(lengths)
    assert len(result.plans) == 40 or result.exhausted


def test_consecutive_pulls_are_one_skeleton():
    a = TaskPlan.parse("pull(f::door2) pull(f::door1) pick(x) place(x, f::space1)")
    b = TaskPlan.parse("pull(f::door1) pull(f::door2) pick(x) place(x, f::space1)")
    assert canonical(a) == canonical(b) == b


def test_k_must_be_positive():
    with pytest.raises(ValueError, match="k must be >= 1"):
        plan_topk(one_fridge_problem(), k=0)


def test_planners_sharing_a_directory_do_not_collide(tmp_path, monkeypatch):
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.chdir(tmp_path)
    problem = generate_problem("fridge-to-fridge", 2)
    with ThreadPoolExecutor(3) as pool:
        results = list(pool.map(lambda _: plan_topk(problem, k=30), range(3)))
    assert len({tuple(p.skeleton for p in r.plans) for r in results}) == 1
    assert list(tmp_path.iterdir()) == []  # K*'s scratch files stay in its own directory


def test_pull_orders_stay_apart():
    # fridge-to-fridge seed 0: fridge1's door2 starts partly open and blocks door1's handle,
    # so the only order that refines pulls door2 first; both orders must be candidates
    from services.planner.problems import generate_problem

    skeletons = {
        p.skeleton for p in plan_topk(generate_problem("fridge-to-fridge", 0), k=100).plans
    }
    assert any("pull(fridge1::door2) pull(fridge1::door1)" in s for s in skeletons)
    assert any("pull(fridge1::door1) pull(fridge1::door2)" in s for s in skeletons)


@pytest.mark.parametrize("problem_set", ["counter-to-storage", "counter-to-pot"])
def test_k_star_finds_each_plan_once(problem_set, tmp_path):
    """Two goals (counter-to-storage) and places into fronted spaces (counter-to-pot) once
    gave K* several grounded copies of one action applicable in one state, so it returned
    each plan up to eight times. The domain's guard and disjunctions exclude each other."""
    from services.planner.task_planning.kstar import _action, _run_kstar
    from shared.domain.pddl import domain_path, problem_to_pddl

    problem = generate_problem(problem_set, 0)
    (tmp_path / "problem.pddl").write_text(problem_to_pddl(problem))
    raw, _ = _run_kstar(domain_path(problem), tmp_path / "problem.pddl", 60, 60.0, tmp_path)
    texts = [" ".join(entry["actions"]) for entry in raw]
    skeletons = {" ".join(str(_action(a)) for a in entry["actions"]) for entry in raw}
    assert len(raw) == 60 and len(set(texts)) == 60 and len(skeletons) == 60


def test_a_goal_that_already_holds_leaves_the_other_to_plan():
    """The guard is on while any goal is open, whichever holds already: here the first."""
    from shared.domain.relations import locate

    problem = generate_problem("counter-to-storage", 0)
    first, second = problem.goal
    item = first.args[0]
    where = locate(problem.scene, item).name
    stays = first.model_copy(update={"args": (item, where)})  # holds from the start
    problem = problem.model_copy(update={"goal": [stays, second]})
    task = ground(problem)
    plans = plan_topk(problem, k=10).plans
    assert len(plans) == 10 and all(task.solves(p) for p in plans)
    assert all(p.actions[-1].args == second.args for p in plans)
