"""bench/compare_models.py: two models' rows paired, and the problems they decided alike
told from the ones they did not."""

from __future__ import annotations

from tests.bench.loading import load_bench

compare_models = load_bench("compare_models")


def row(seconds: float, plan: str, refined: int, sampled: int = 0, wasted: float = 0.0) -> dict:
    return {
        "total_seconds": seconds,
        "refinement_seconds": seconds / 2,
        "scoring_seconds": 0.01,
        "wasted_seconds": wasted,
        "infeasible_sampled": sampled,
        "plan": plan,
        "plans_refined": refined,
        "code": "abc",
        "success": plan is not None,
        "valid": plan is not None,
    }


SHORT = "pull(fridge1::door1) pick(apple1) place(apple1, fridge1::space1)"
LONG = "pull(fridge1::door1) pull(fridge1::door2) pick(apple1) place(apple1, fridge1::space1)"


def test_problems_decided_alike_are_left_out_of_the_differing_sums():
    a = {1: row(1.0, SHORT, 1), 2: row(3.0, SHORT, 3, sampled=2, wasted=1.5), 3: row(2.0, LONG, 1)}
    b = {1: row(1.4, SHORT, 1), 2: row(1.2, LONG, 1), 3: row(2.5, LONG, 2, sampled=1, wasted=0.4)}
    out = compare_models.compare(a, b)
    assert out["same_decisions"] == 1  # problem 1: the same solution after one refinement
    differing = out["differing"]
    assert differing["seeds"] == [2, 3] and differing["problems"] == 2
    assert differing["a_total_seconds_sum"] == 5.0 and differing["b_total_seconds_sum"] == 3.7
    assert differing["a_infeasible_sampled_sum"] == 2 and differing["b_infeasible_sampled_sum"] == 1
    assert differing["b_faster"] == 1
    assert out["a_solution_actions_mean"] == (3 + 3 + 4) / 3
    assert out["b_solution_actions_mean"] == (3 + 4 + 4) / 3
    assert out["b_faster"] == 1  # problem 2 (problem 1's is the machine's)
