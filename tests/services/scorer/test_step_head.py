"""The step head: trained from where the labels say a plan failed, ignored in scoring."""

from __future__ import annotations

import pytest
import torch

from services.scorer.batch import NO_STEP_TARGET, Item, step_targets
from services.scorer.checkpoint import load_model, read_checkpoint
from services.scorer.data import examples_from_records
from services.scorer.inference import load_scorer
from services.scorer.model import PigiConfig, PigiNet, step_loss
from shared.schemas import TaskPlan
from shared.schemas.dataset import LabelledPlan, LabelSource
from tests.builders import one_fridge_problem, solved_record, train_tiny

N = NO_STEP_TARGET


def _item(n_actions: int, label: int, failed_at: int | None = None) -> Item:
    return Item(feats=None, plan=[[]] * n_actions, label=label, failed_at=failed_at)


def test_step_targets_say_up_to_which_action_a_plan_refined():
    targets = step_targets(
        [
            _item(3, 1),  # feasible: every prefix refines
            _item(4, 0, failed_at=1),  # the second action failed: it and all after it
            _item(2, 0, failed_at=0),
            _item(3, 0),  # never refined: where it fails is unknown
            _item(2, 0, failed_at=5),  # a failing action past the end counts as the last
        ]
    )
    assert targets.tolist() == [
        [1, 1, 1, N],
        [1, 0, 0, 0],
        [0, 0, N, N],
        [N, N, N, N],
        [1, 0, N, N],
    ]


def test_examples_carry_the_action_each_infeasible_plan_failed_at():
    plans = [
        LabelledPlan(plan="pick(tomato1)", label=1, source=LabelSource.SOLUTION),
        LabelledPlan(
            plan="pick(tomato1) place(tomato1, fridge1::space1)",
            label=0,
            source=LabelSource.REFINED,
            failed_action=1,
        ),
        LabelledPlan(plan="pick(tomato2)", label=0, source=LabelSource.IRRELEVANT),
    ]
    record = solved_record("table-to-fridge", 0, plans, problem=one_fridge_problem())
    (example,) = examples_from_records([record])
    assert example.failed_at == [None, 1, None]


def test_the_step_loss_learns_only_from_the_steps_the_labels_speak_for():
    torch.manual_seed(0)
    model = PigiNet(PigiConfig(d_model=16, d_ff=32, step_head=True, use_images=False))
    hidden = torch.randn(2, 5, 16, requires_grad=True)
    unknown = torch.full((2, 3), N)
    assert step_loss(model, hidden, unknown).item() == 0.0
    one = torch.tensor([[1.0, 0.0, N], [N, N, N]])
    expected = torch.nn.functional.binary_cross_entropy_with_logits(
        model.step_head(hidden[0, :2]).squeeze(-1), torch.tensor([1.0, 0.0])
    )
    assert step_loss(model, hidden, one).item() == pytest.approx(expected.item())
    step_loss(model, hidden, one).backward()
    assert hidden.grad[1].abs().sum() == 0 and hidden.grad[0, 2:].abs().sum() == 0


def test_a_model_trained_with_the_step_loss_keeps_its_head_and_scores(tiny_dataset, tmp_path):
    out = tmp_path / "step.pt"
    progress = train_tiny(tiny_dataset, out, epochs=1, step_weight=0.5)
    assert progress["train_config"]["step_weight"] == 0.5
    assert progress["history"][0]["train_step_loss"] > 0
    assert read_checkpoint(out)["config"]["step_head"] is True
    model, _ = load_model(out)
    assert model.step_head.weight.shape == (1, model.config.d_model)
    scores = load_scorer(str(out)).score(
        one_fridge_problem(), [TaskPlan.parse("pick(tomato1) place(tomato1, fridge1::space1)")]
    )
    assert len(scores) == 1 and 0.0 <= scores[0] <= 1.0
    with pytest.raises(ValueError, match="step_weight"):
        train_tiny(tiny_dataset, out, epochs=1, step_weight=-1.0)
