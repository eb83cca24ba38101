"""The context-once model (`PigiConfig.context_once`): each problem's goal and init tokens
are encoded once and its plans read them. Its split forward must equal the same encoder
layers run on each plan's whole sequence with the matching mask, and a plan's score must
not depend on the plans beside it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from services.scorer.batch import Item, collate, collate_split
from services.scorer.features import GOAL, INIT, PLAN, Vocabulary, featurize, plan_tokens
from services.scorer.model import PigiConfig, PigiNet
from shared.schemas import TaskPlan
from tests.builders import one_fridge_problem

SMALL = {"d_model": 32, "d_ff": 64, "cnn_channels": (8, 16), "dropout": 0.0, "max_len": 64}
PLANS = [
    "pick(tomato1) place(tomato1, fridge1::space1)",
    "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)",
    "pull(fridge1::door1) pick(tomato1) place(tomato1, table1)",
]


def _model(seed: int = 0, **options) -> PigiNet:
    torch.manual_seed(seed)
    model = PigiNet(PigiConfig(**SMALL, context_once=True, **options)).eval()
    model.text_table.normal_(generator=torch.Generator().manual_seed(seed))
    return model


def _items(model: PigiNet, door: float = 0.0, seed: int = 0) -> list[Item]:
    problem = one_fridge_problem(door)
    rng = np.random.default_rng(seed)
    names = ["tomato1", "table1", "fridge1::space1", "fridge1::door1"]
    crops = {n: [rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)] for n in names}
    vocab = Vocabulary(model.config.words)
    feats = featurize(problem, crops, vocab)
    return [Item(feats, plan_tokens(TaskPlan.parse(p), vocab, feats), 1.0) for p in PLANS]


def _prefix_mask(ttype: torch.Tensor, n_head: int, causal: bool = False) -> torch.Tensor:
    """True = may not attend: context tokens see the context alone, plan tokens see
    everything real (`causal`: of the plan, their own and earlier actions alone); padding
    is never seen."""
    is_plan = ttype == PLAN
    blocked = ~is_plan.unsqueeze(2) & is_plan.unsqueeze(1)
    if causal:
        t = ttype.shape[1]
        later = torch.ones(t, t, dtype=torch.bool).triu(1)
        blocked = blocked | (is_plan.unsqueeze(2) & is_plan.unsqueeze(1) & later)
    blocked = blocked | (ttype == 0).unsqueeze(1)
    return blocked.repeat_interleave(n_head, dim=0)


@pytest.mark.parametrize("causal", [False, True])
def test_split_forward_equals_the_encoder_on_whole_sequences(causal):
    model = _model(plan_causal=causal)
    items = _items(model) + _items(model, door=1.2, seed=1)
    split = collate_split(items, model.config.max_len)
    whole = collate(items, max_len=200)  # nothing dropped: the same tokens, one sequence each
    assert set(whole["ttype"].unique().tolist()) <= {0, PLAN, GOAL, INIT}
    with torch.no_grad():
        ours, _ = model(split)
        objects = model.encode_objects(whole)
        x = model.tokens(whole, objects)
        mask = _prefix_mask(whole["ttype"], model.config.n_head, causal)
        y = model.transformer(x, mask=mask)
        # the first action's output, or with a causal plan its last action's
        at = [len(it.plan) - 1 if causal else 0 for it in items]
        theirs = model.head(y[torch.arange(len(items)), at]).squeeze(-1)
    assert torch.allclose(ours, theirs, atol=1e-5)
    assert split["ctx_kinds"].shape[0] == 2  # two problems, each context laid out once


def test_a_plans_score_does_not_depend_on_its_batch():
    model = _model(1)
    items = _items(model)
    with torch.no_grad():
        together, _ = model(collate_split(items, model.config.max_len, seed=0))
        alone = [model(collate_split([it], model.config.max_len, seed=0))[0] for it in items]
    assert torch.allclose(together, torch.cat(alone), atol=1e-5)
    assert len(set(together.tolist())) == len(PLANS)  # the plans are told apart


def test_later_actions_reach_the_readout():
    """The readout is the first plan token, and it sees the whole plan: two plans that
    differ only in their last action score differently even in a one-layer model."""
    torch.manual_seed(0)
    # objects by slot embedding (far apart), not by an untrained CNN (nearly alike)
    config = PigiConfig(**{**SMALL, "n_layer": 1}, context_once=True, use_images=False)
    model = PigiNet(config).eval()
    model.text_table.normal_(generator=torch.Generator().manual_seed(2))
    items = _items(model)[1:]
    with torch.no_grad():
        logits, _ = model(collate_split(items, model.config.max_len))
    assert abs(float(logits[0] - logits[1])) > 1e-3


def test_a_causal_plans_actions_do_not_see_the_ones_after_them():
    """With `plan_causal` a plan's outputs up to an action are those of its prefix, so two
    plans that share their first actions agree there; the score, read at the last action,
    still tells them apart."""
    model = _model(2, plan_causal=True)
    items = _items(model)[1:]  # pull, pick, then a place in the fridge or on the table
    batch = collate_split(items, model.config.max_len)
    with torch.no_grad():
        logits, _, y = model(batch, return_hidden=True)
    assert torch.allclose(y[0, :2], y[1, :2], atol=1e-6)
    assert not torch.allclose(y[0, 2], y[1, 2], atol=1e-4)
    assert abs(float(logits[0] - logits[1])) > 1e-4
    with pytest.raises(ValueError, match="plan_causal"):
        PigiNet(PigiConfig(**SMALL, plan_causal=True))


def test_max_len_bounds_the_context_and_drops_init_once_per_problem():
    model = _model()
    items = _items(model)
    n_goal = len(items[0].feats.goal)
    batch = collate_split(items, max_len=8, generator=torch.Generator().manual_seed(3))
    assert batch["ctx_ttype"].shape == (1, 8)
    assert (batch["ctx_ttype"][0] == GOAL).sum() == n_goal
    assert (batch["ctx_ttype"][0] == INIT).sum() == 8 - n_goal
    assert batch["problem"].tolist() == [0, 0, 0]
    assert batch["ttype"].shape[1] == max(len(it.plan) for it in items)


def test_training_step_runs_with_dropout():
    torch.manual_seed(0)
    model = PigiNet(PigiConfig(**{**SMALL, "dropout": 0.1}, context_once=True)).train()
    batch = collate_split(_items(model), model.config.max_len)
    _, loss = model(batch, batch["labels"])
    loss.backward()
    grads = [p.grad for p in model.transformer.parameters() if p.grad is not None]
    assert grads and all(torch.isfinite(g).all() for g in grads)


@pytest.mark.parametrize("causal", [False, True])
@pytest.mark.parametrize("empty_first", [True, False])
def test_an_empty_plan_scores(empty_first, causal):
    model = _model(plan_causal=causal)
    items = _items(model)
    empty = Item(items[0].feats, [], 0.0)
    batch = collate_split([empty, *items] if empty_first else [*items, empty], 64)
    with torch.no_grad():
        logits, _ = model(batch)
    assert torch.isfinite(logits).all()
