"""The planner's validation metrics and the ranking losses."""

from __future__ import annotations

import math

import pytest
import torch

from services.scorer.loss_names import LOSSES, check, ranking_of
from services.scorer.losses import cost_gains, ranking_loss, total_loss
from services.scorer.metrics import (
    Ranked,
    infeasible_before,
    planning,
    refine_seconds,
    unattempted_above,
)
from services.scorer.selection import selection_key


def test_infeasible_before_follows_the_planners_order():
    # scores tie at 0.9: the shorter plan (length 2, infeasible) is refined first
    assert infeasible_before(Ranked([0.9, 0.9, 0.2], [1, 0, 0], [3, 2, 1])) == 1
    assert infeasible_before(Ranked([0.1, 0.8], [1, 0], [2, 2])) == 1
    assert infeasible_before(Ranked([0.9, 0.8], [1, 0], [2, 2])) == 0
    assert infeasible_before(Ranked([0.9, 0.8], [0, 0], [2, 2])) is None


def test_plans_the_opening_check_refuses_cost_nothing():
    group = Ranked([0.9, 0.8, 0.7, 0.1], [0, 0, 0, 1], [2, 2, 2, 2], [True, False, True, False])
    assert infeasible_before(group) == 3
    assert infeasible_before(group, sampled_only=True) == 1
    assert infeasible_before(Ranked([0.9, 0.1], [0, 1], [2, 2]), sampled_only=True) == 1


def test_planning_metrics_skip_problems_without_a_feasible_plan():
    groups = [
        Ranked([0.9, 0.1], [1, 0], [2, 2]),  # 0 before
        Ranked([0.9, 0.8, 0.7, 0.1], [0, 0, 0, 1], [2, 2, 2, 2], [True, True, False, False]),
        Ranked([0.5], [0], [1]),  # no feasible plan: left out
    ]
    m = planning(groups)
    assert m["top1"] == 0.5
    assert m["infeasible_before_mean"] == 1.5
    assert m["infeasible_before_median"] == 1.5
    assert m["sampled_top1"] == 0.5 and m["sampled_infeasible_before_mean"] == 0.5
    assert all(math.isnan(v) for v in planning([Ranked([0.5], [0], [1])]).values())


@pytest.mark.parametrize("kind", ["pairwise", "listwise"])
def test_ranking_losses_fall_when_feasible_plans_rank_first(kind):
    labels = torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0])
    sizes = [3, 2]
    right = torch.tensor([2.0, -1.0, -2.0, -1.0, 1.0])
    wrong = torch.tensor([-2.0, 1.0, 2.0, 1.0, -1.0])
    assert ranking_loss(kind, right, labels, sizes) < ranking_loss(kind, wrong, labels, sizes)
    logits = wrong.clone().requires_grad_(True)
    ranking_loss(kind, logits, labels, sizes).backward()
    assert logits.grad[0] < 0 and logits.grad[4] < 0  # descent raises the feasible plans
    assert logits.grad[1] > 0 and logits.grad[3] > 0


def test_problems_with_one_class_add_nothing_to_a_ranking_loss():
    labels = torch.tensor([1.0, 1.0, 0.0, 0.0])
    logits = torch.tensor([0.3, -0.2, 0.5, 0.1], requires_grad=True)
    loss = ranking_loss("listwise", logits, labels, [2, 2])
    assert loss.item() == 0.0
    loss.backward()  # still part of the graph
    # listwise is -log of the softmax mass on the feasible plans
    one = ranking_loss("listwise", torch.tensor([0.0, 0.0]), torch.tensor([1.0, 0.0]), [2])
    assert one.item() == pytest.approx(math.log(2))


def test_total_loss_combines_bce_and_a_ranking_term():
    logits = torch.tensor([1.0, -1.0])
    labels = torch.tensor([0.0, 1.0])
    bce = torch.tensor(0.7)
    assert total_loss("bce", logits, labels, [2], bce) is bce
    both = total_loss("bce+pairwise", logits, labels, [2], bce, rank_weight=2.0)
    rank = ranking_loss("pairwise", logits, labels, [2])
    assert both.item() == pytest.approx(0.7 + 2.0 * rank.item())
    assert total_loss("pairwise", logits, labels, [2], bce).item() == pytest.approx(rank.item())
    assert "bce+listwise" in LOSSES
    assert [ranking_of(name) for name in LOSSES] == [
        None, "pairwise", "listwise", "pairwise", "listwise"
    ]  # fmt: skip
    with pytest.raises(ValueError, match="loss"):
        check("hinge")


def test_selection_prefers_the_planners_metric_then_fewer_infeasible_plans():
    base = {"top1": 0.8, "infeasible_before_mean": 0.5, "auroc": 0.9, "loss": 0.3}
    worse_top1 = {**base, "top1": 0.7, "auroc": 0.99}
    fewer = {**base, "infeasible_before_mean": 0.3}
    assert selection_key(base, "top1") > selection_key(worse_top1, "top1")
    assert selection_key(fewer, "top1") > selection_key(base, "top1")
    # lower is better for the count
    assert selection_key(fewer, "infeasible_before_mean") > selection_key(
        base, "infeasible_before_mean"
    )
    nan = {**base, "top1": float("nan")}
    assert selection_key(base, "top1") > selection_key(nan, "top1")


@pytest.mark.parametrize("kind", ["pairwise", "listwise"])
def test_excluded_plans_leave_the_ranking_term_but_not_bce(kind):
    # problem 1: a feasible plan, a precheck-refused negative scored above it, a sampled
    # negative; problem 2: only a precheck-refused negative beside its feasible plan
    logits = torch.tensor([0.5, 3.0, -1.0, 0.0, 2.0], requires_grad=True)
    labels = torch.tensor([1.0, 0.0, 0.0, 1.0, 0.0])
    exclude = torch.tensor([False, True, False, False, True])
    kept = ranking_loss(kind, logits, labels, [3, 2], exclude)
    alone = ranking_loss(kind, torch.tensor([0.5, -1.0]), torch.tensor([1.0, 0.0]), [2])
    assert kept.item() == pytest.approx(alone.item())  # problem 2 has nothing left to rank
    kept.backward()
    assert logits.grad[1] == 0 and logits.grad[4] == 0
    bce = torch.tensor(0.7)
    both = total_loss(f"bce+{kind}", logits, labels, [3, 2], bce, exclude=exclude)
    assert both.item() == pytest.approx(0.7 + alone.item())
    assert ranking_loss(kind, logits, labels, [3, 2]) > kept  # the excluded plan counted


def test_refine_seconds_adds_the_plans_refined_up_to_the_first_feasible():
    group = Ranked(
        scores=[0.9, 0.8, 0.7, 0.1],
        labels=[0, 0, 1, 0],
        lengths=[2, 2, 3, 2],
        seconds=[4.0, None, 1.5, 2.0],
    )
    # 4 s, then a plan never refined (the mean failed plan: 3 s), then the feasible 1.5 s.
    assert refine_seconds(group) == pytest.approx(8.5)
    assert refine_seconds(Ranked([0.5], [0], [2], seconds=[1.0])) is None
    assert planning([group])["refine_seconds_mean"] == pytest.approx(8.5)


def test_cost_gains_prefer_the_fastest_feasible_plan_of_each_problem():
    seconds = [2.0, 1.0, 5.0, None, 3.0, 6.0]
    labels = [1, 1, 0, 1, 1, 1]
    gains = cost_gains(seconds, labels, [4, 2], power=1.0)
    assert gains == pytest.approx([0.5, 1.0, 1.0, 1.0, 1.0, 0.5])
    assert cost_gains(seconds, labels, [4, 2], power=0.0) == [1.0] * 6


@pytest.mark.parametrize("kind", ["listwise", "pairwise"])
def test_gains_make_a_ranking_loss_prefer_the_cheaper_feasible_plan(kind):
    labels = torch.tensor([1.0, 1.0, 0.0])
    gain = torch.tensor([1.0, 0.1, 1.0])  # the first feasible plan refines 10x faster
    cheap_first = torch.tensor([2.0, 0.0, -1.0])
    dear_first = torch.tensor([0.0, 2.0, -1.0])
    plain = [ranking_loss(kind, s, labels, [3]) for s in (cheap_first, dear_first)]
    weighted = [ranking_loss(kind, s, labels, [3], gain=gain) for s in (cheap_first, dear_first)]
    assert plain[0] == pytest.approx(float(plain[1]))  # alike without gains
    assert weighted[0] < weighted[1]


def test_unattempted_plans_scored_above_the_first_feasible_one_are_counted():
    """The planner refines unattempted plans too: those above the first feasible plan in
    the model's order come before it. Reported only where some problem has any."""
    first = Ranked(scores=[0.9, 0.5, 0.2], labels=[0, 1, 0], lengths=[1, 1, 1],
                   unattempted=[0.95, 0.6, 0.1])  # fmt: skip
    second = Ranked(scores=[0.8, 0.3], labels=[1, 0], lengths=[1, 1], unattempted=[0.7])
    none = Ranked(scores=[0.4], labels=[0], lengths=[1], unattempted=[0.9])
    assert unattempted_above(first) == 2 and unattempted_above(second) == 0
    assert unattempted_above(none) is None
    out = planning([first, second, none])
    assert out["unattempted_above_mean"] == 1.0
    assert math.isclose(out["unattempted_first"], 2 / 3)  # first and none put one first
    plain = planning([Ranked(scores=[0.8, 0.3], labels=[1, 0], lengths=[1, 1])])
    assert "unattempted_above_mean" not in plain and "unattempted_first" not in plain
