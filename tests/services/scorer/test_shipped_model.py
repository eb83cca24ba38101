"""The shipped checkpoints know a closed door when they see one: on a held-out problem (the
hand-built golden scene, never in any training set), the plan that opens the door first
outscores the plan that reaches through it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from services.planner.task_planning import plan_topk
from tests.builders import one_fridge_problem

MODELS = sorted((Path(__file__).resolve().parents[3] / "models").glob("*.pt"))


@pytest.fixture(scope="module")
def plans():
    problem = one_fridge_problem(door_angle=0.0)
    by_skeleton = {p.skeleton: p for p in plan_topk(problem, k=20).plans}
    feasible = by_skeleton["pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"]
    blocked = by_skeleton["pick(tomato1) place(tomato1, fridge1::space1)"]
    return problem, feasible, blocked


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_a_shipped_model_orders_feasible_above_blocked(model, plans):
    from services.scorer.cli import load_scorer

    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    problem, feasible, blocked = plans
    scorer = load_scorer(str(model))
    good, bad = scorer.score(problem, [feasible, blocked])
    # the planner refines in descending score: the feasible plan first, and not deferred
    assert good > bad, (model.name, good, bad)
    assert good >= 0.5, (model.name, good, bad)


def test_models_are_shipped():
    assert MODELS, "no checkpoint under models/"
