"""The label-ceiling bench (bench/label_ceiling.py): which plans it refines again, the odds
scorer it builds from the fresh tries, and the metrics it reports against the labels."""

from __future__ import annotations

import pytest

from services.scorer.data import Example
from shared.schemas import TaskPlan
from shared.schemas.dataset import LabelSource
from tests.bench.loading import load_bench
from tests.builders import one_fridge_problem


@pytest.fixture(scope="module")
def ceiling():
    return load_bench("label_ceiling")


PLANS = [
    "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)",  # the solution
    "pick(tomato1) place(tomato1, fridge1::space1)",  # refused by the opening check
    "pick(tomato1) place(tomato1, table1)",  # refined, failed (a stand-in)
    "pull(fridge1::door1) pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)",
]


def _example() -> Example:
    return Example(
        problem=one_fridge_problem(),
        key="data/table-to-fridge:table-to-fridge:0",
        plans=[TaskPlan.parse(p) for p in PLANS],
        labels=[1, 0, 0, 0],
        sources=[
            LabelSource.SOLUTION,
            LabelSource.REFINED,
            LabelSource.REFINED,
            LabelSource.IRRELEVANT,
        ],
        prechecked=[False, True, False, False],
    )


def test_only_plans_that_reached_sampling_are_refined_again(ceiling):
    assert ceiling.sampled(_example()) == [0, 2]


def test_odds_rank_sampled_plans_above_those_known_infeasible(ceiling):
    row = {"tries": {"0": [True, True, False], "2": [False, False, False]}}
    odds = ceiling.odds(_example(), row)
    assert odds[0] == pytest.approx(2.5 / 4)
    assert odds[2] == pytest.approx(0.5 / 4)  # failed every try, still above the refused
    assert odds[1] == odds[3] == 0.0
    assert ceiling.fresh_labels(_example(), row) == [1, 0, 0, 0]
    row = {"tries": {"0": [False, False, True], "2": [True, True, False]}}
    assert ceiling.fresh_labels(_example(), row) == [0, 0, 1, 0]


def test_metrics_score_an_order_against_the_labels(ceiling):
    example = _example()
    right = ceiling.metrics([example], [[0.9, 0.1, 0.2, 0.0]], [example.labels])
    assert right["top1"] == 1.0 and right["auroc"] == 1.0 and right["accuracy"] == 1.0
    wrong = ceiling.metrics([example], [[0.2, 0.1, 0.9, 0.0]], [example.labels])
    assert wrong["top1"] == 0.0 and wrong["infeasible_before_mean"] == 1.0
    assert wrong["auroc"] == pytest.approx(2 / 3, abs=1e-3)  # reported to 3 places


def test_refine_again_tries_each_sampled_plan_with_fresh_draws(ceiling):
    """Real refinement on the golden one-door problem: each sampled plan gets its fresh
    tries, and the door pulled, the tomato goes in."""
    example = _example()
    row = ceiling.refine_again(example, seeds=2)
    assert row["key"] == example.key and row["seeds"] == 2
    assert set(row["tries"]) == {"0", "2"}
    assert all(len(t) == 2 for t in row["tries"].values())
    assert any(row["tries"]["0"])  # the door pulled, the tomato goes in
