"""The planning bench's paired comparison of two versions (bench/planning_reference.py)."""

from __future__ import annotations

import pytest

from tests.bench.loading import load_bench


@pytest.fixture(scope="module")
def reference():
    return load_bench("planning_reference")


def _row(seed: int, seconds: float | None, plan: str | None = None) -> dict:
    return {
        "seed": seed,
        "success": seconds is not None,
        "success_refinement_seconds": seconds,
        "success_plan": plan,
    }


def test_paired_ratios_use_the_seeds_both_solved_and_the_same_plan_apart(reference):
    ours = [_row(0, 1.0, "a"), _row(1, 2.0, "b"), _row(2, 3.0, "c"), _row(3, 5.0, "d")]
    theirs = [_row(0, 2.0, "a"), _row(1, 2.0, "x"), _row(2, 1.0, "c"), _row(3, None)]
    result = reference.paired(ours, theirs)
    assert result["seeds_both_solved"] == 3  # seed 3 only we solved
    assert result["median_ratio_per_successful_refinement"] == 1.0  # ratios 0.5, 1, 3
    low, high = result["ratio_95_interval"]
    assert 0.5 <= low <= 1.0 <= high <= 3.0
    assert result["seeds_solved_with_the_same_plan"] == 2  # seeds 0 and 2
    assert result["same_plan_median_seconds"] == {"working_tree": 2.0, "reference": 1.5}
    assert result["same_plan_ratio_of_medians"] == round(2.0 / 1.5, 3)


def test_no_seed_solved_by_both_says_so(reference):
    assert reference.paired([_row(0, 1.0)], [_row(0, None)]) == {"seeds_both_solved": 0}
