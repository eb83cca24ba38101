"""The shipped checkpoints know a closed door when they see one: on a held-out problem (the
hand-built golden scene, never in any training set), the plan that opens the door first
outscores the plan that reaches through it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from services.planner.batch_sorted import PlannerConfig, batch_floor
from services.planner.task_planning import plan_topk
from tests.builders import one_fridge_problem

MODELS = sorted((Path(__file__).resolve().parents[3] / "models").glob("*.pt"))


@pytest.fixture(scope="module")
def plans():
    problem = one_fridge_problem(door_angle=0.0)
    candidates = plan_topk(problem, k=20).plans
    by_skeleton = {p.skeleton: p for p in candidates}
    feasible = by_skeleton["pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"]
    blocked = by_skeleton["pick(tomato1) place(tomato1, fridge1::space1)"]
    return problem, feasible, blocked, candidates


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_a_shipped_model_orders_feasible_above_blocked(model, plans):
    from services.scorer.cli import load_scorer

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    problem, feasible, blocked, candidates = plans
    scorer = load_scorer(str(model))
    good, bad = scorer.score(problem, [feasible, blocked])
    # the planner refines in descending score: the feasible plan first, and not set aside
    # (its scores are odds: with one plan of the batch likelier than not, or none, every
    # plan over the authors' floor is refined in turn)
    floor = batch_floor(
        scorer.score(problem, candidates), PlannerConfig.from_options(planner="pigi")
    )
    assert good > bad, (model.name, good, bad)
    assert good >= floor, (model.name, good, floor)


def test_models_are_shipped():
    assert MODELS, "no checkpoint under models/"
