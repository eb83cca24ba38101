"""Tiny-dataset training: loss falls, metrics are reported, checkpoints round-trip."""

from __future__ import annotations

import math

import pytest
import torch

from services.scorer.checkpoint import load_model, read_checkpoint
from services.scorer.data import (
    cached_crops,
    examples_from_records,
    read_records,
    split_by_problem,
)
from services.scorer.inference import Scorer, load_scorer
from services.scorer.metrics import auroc
from shared.schemas import TaskPlan
from tests.builders import train_tiny


def test_split_is_by_problem(tiny_dataset):
    examples = examples_from_records(read_records(tiny_dataset))
    train, val = split_by_problem(examples, 0.1, seed=0)
    assert len(val) == 1 and len(train) == 9
    assert not {e.key for e in train} & {e.key for e in val}


def test_crops_are_cached(tiny_dataset):
    examples = examples_from_records(read_records(tiny_dataset))[:2]
    cached_crops(tiny_dataset, examples)
    assert (tiny_dataset / "cache" / "scorer-crops-64.npz").exists()


def test_a_cached_seed_whose_problem_changed_is_rendered_again(tiny_dataset, tmp_path, monkeypatch):
    """The cache is keyed by set and seed; a regenerated problem must not get the crops of
    the one it replaced."""
    import dataclasses

    from services.scorer import data

    examples = examples_from_records(read_records(tiny_dataset))[:1]  # cached in tmp_path
    rendered: list[int] = []
    real = data.render_crops

    def counting(problem, renderer):
        rendered.append(problem.seed)
        return real(problem, renderer)

    monkeypatch.setattr(data, "render_crops", counting)
    cached_crops(tmp_path, examples)
    cached_crops(tmp_path, examples)
    assert len(rendered) == 1  # the second call found it cached
    regenerated = examples[0].problem.model_copy(update={"seed": examples[0].problem.seed + 1})
    changed = [dataclasses.replace(examples[0], problem=regenerated)]  # same key
    cached_crops(tmp_path, changed)
    assert len(rendered) == 2
    # the same problem seen by cameras of another size (the preset changed) is rendered again
    from services.renderer import presets

    width, height = presets.FRIDGES_SIZE
    monkeypatch.setattr(presets, "FRIDGES_SIZE", (width // 2, height // 2))
    cached_crops(tmp_path, changed)
    assert len(rendered) == 3


@pytest.mark.slow
def test_training_loss_falls(trained):
    _, progress = trained
    losses = [row["train_loss"] for row in progress["history"]]
    assert losses[-1] < losses[0]
    val = progress["history"][-1]["val"]
    for name in ("accuracy", "precision", "recall", "f1", "auroc"):
        assert name in val
    assert progress["pos_weight"] > 1.0


def test_checkpoint_round_trip_identical_scores(loadable, tiny_dataset):
    path, _ = loadable
    blob = read_checkpoint(path)
    assert {"config", "model", "vocabulary", "normalisation", "progress"} <= set(blob)
    record = read_records(tiny_dataset)[0]
    plans = [TaskPlan.parse(p.plan) for p in record.plans]
    model, _ = load_model(path)
    first = Scorer(model=model, device="cpu").score(record.problem, plans)
    second = load_scorer(str(path), device="cpu").score(record.problem, plans)
    assert first == second
    assert len(first) == len(plans) and all(0.0 <= s <= 1.0 for s in first)
    # batched scores equal one-at-a-time scores
    scorer = load_scorer(str(path), device="cpu")
    alone = [scorer.score(record.problem, [p])[0] for p in plans[:3]]
    assert all(math.isclose(a, b, abs_tol=1e-5) for a, b in zip(alone, first[:3], strict=True))


def test_the_weight_average_moves_by_its_decay_each_step():
    from services.scorer.train import weight_average

    model = torch.nn.Linear(1, 1, bias=False)
    averaged = weight_average(model, 0.75)
    with torch.no_grad():
        model.weight.fill_(4.0)
        averaged.update_parameters(model)  # the first step: the weights as they are
        model.weight.fill_(8.0)
        averaged.update_parameters(model)
    assert averaged.module.weight.item() == pytest.approx(0.75 * 4.0 + 0.25 * 8.0)
    assert weight_average(model, None) is None


def test_a_model_trained_with_ema_keeps_the_averaged_weights(tiny_dataset, loadable, tmp_path):
    plain, _ = loadable
    out = tmp_path / "ema.pt"
    progress = train_tiny(tiny_dataset, out, epochs=1, ema=0.5)
    assert progress["train_config"]["ema"] == 0.5
    ema, before = read_checkpoint(out)["model"], read_checkpoint(plain)["model"]
    # the same seed and draws as `loadable`: only the averaging differs
    assert any(not torch.equal(ema[k], before[k]) for k in before)
    with pytest.raises(ValueError, match="ema"):
        train_tiny(tiny_dataset, out, epochs=1, ema=1.0)


def test_the_time_cap_cuts_an_epoch_short_and_validates_what_it_trained(tiny_dataset, tmp_path):
    """The cap is checked before each step, not after each epoch: with it spent at once, a
    run of three epochs of three steps trains one step, validates it and keeps it."""
    out = tmp_path / "capped.pt"
    progress = train_tiny(tiny_dataset, out, epochs=3, max_minutes=0.0)
    assert progress["epochs_run"] == 1 and len(progress["history"]) == 1
    (row,) = progress["history"]
    assert row["steps"] == 1 and "val" in row
    assert progress["best_epoch"] == 1
    load_model(out)
    uncapped = train_tiny(tiny_dataset, tmp_path / "whole.pt", epochs=1)
    assert "steps" not in uncapped["history"][0]


def test_auroc():
    assert auroc([0.1, 0.9], [0, 1]) == 1.0
    assert auroc([0.9, 0.1], [0, 1]) == 0.0


def test_thinning_drops_only_irrelevant_negatives():
    import numpy as np

    from services.scorer.data import Example
    from shared.schemas import TaskPlan
    from shared.schemas.dataset import LabelSource
    from tests.builders import one_fridge_problem

    plans = [TaskPlan.parse(f"pick(tomato{i})") for i in range(7)]
    sources = [LabelSource.SOLUTION, LabelSource.REFINEMENT_FAILED] + [LabelSource.IRRELEVANT] * 5
    ex = Example(one_fridge_problem(), "k", plans, [1, 0, 0, 0, 0, 0, 0], [str(s) for s in sources])
    thin = ex.thinned(2, np.random.default_rng(0))
    assert len(thin.plans) == 4 and thin.labels[:2] == [1, 0]
    assert thin.sources.count(LabelSource.IRRELEVANT) == 2
    assert ex.thinned(9, np.random.default_rng(0)) is ex


@pytest.mark.parametrize(
    "context_once", [pytest.param(False, marks=pytest.mark.slow), True]
)  # two trainings: the shipped context-once one in `make test`
def test_two_datasets_report_validation_per_dataset(tiny_dataset, tmp_path, context_once):
    """One model for several sets: the kept epoch's validation metrics, per dataset; and
    (context-once) a model that reads each problem's context once trains, saves, loads
    and scores each plan as it does in a batch."""
    import shutil

    from services.scorer.train import TrainConfig, train

    second = tmp_path / "copy"
    shutil.copytree(tiny_dataset, second)
    cfg = TrainConfig(
        datasets=[str(tiny_dataset), str(second)],
        out=str(tmp_path / "two.pt"),
        epochs=1,
        batch_problems=4,
        val_fraction=0.2,
        progress=False,
        device="cpu",
        select="top1",
        loss="bce+listwise",  # the ranking term's batching runs too
        cost_power=1.0,  # and its gains from the labels' refinement seconds
        irrelevant_per_problem=2,
        model={
            "d_model": 16,
            "d_ff": 32,
            "cnn_channels": (4, 8, 8, 8),
            "dropout": 0.0,
            "object_ids": True,  # the training loop's tag shuffling runs too
            "context_once": context_once,
        },
    )
    progress = train(cfg)
    from services.scorer.checkpoint import load_model

    config = load_model(cfg.out, "cpu")[0].config
    assert config.object_ids and config.context_once == context_once
    record = read_records(tiny_dataset)[0]
    plans = [TaskPlan.parse(p.plan) for p in record.plans][:4]
    scorer = load_scorer(cfg.out, device="cpu")
    batched = scorer.score(record.problem, plans)
    alone = [scorer.score(record.problem, [p])[0] for p in plans]
    assert all(math.isclose(a, b, abs_tol=1e-5) for a, b in zip(alone, batched, strict=True))
    by = progress["metrics_by_dataset"]
    assert set(by) == {str(tiny_dataset), str(second)}
    assert sum(m.get("n", 0) for m in by.values()) == progress["metrics"]["n"]
    for name in (
        "top1",
        "infeasible_before_mean",
        "refine_seconds_mean",
        "balanced_accuracy",
        "auroc",
    ):
        assert name in progress["metrics"]
    with pytest.raises(ValueError, match="select"):
        train(TrainConfig(datasets=cfg.datasets, out=cfg.out, select="luck"))
    with pytest.raises(ValueError, match="loss"):
        train(TrainConfig(datasets=cfg.datasets, out=cfg.out, loss="luck"))


def test_only_solved_problems_of_a_clean_dataset_train(tiny_dataset):
    """A clean-label record that timed out labels nothing; a paper-label one keeps its
    negatives, as the paper does."""
    from shared.schemas.dataset import RecordStatus

    record = read_records(tiny_dataset)[0]
    timed_out = record.model_copy(update={"status": RecordStatus.TIMEOUT})
    assert len(examples_from_records([timed_out.model_copy(update={"labels": "paper"})])) == 1
    assert examples_from_records([timed_out.model_copy(update={"labels": "refined"})]) == []
    solved = record.model_copy(update={"status": RecordStatus.SOLVED, "labels": "refined"})
    assert len(examples_from_records([solved])) == 1


def test_a_balanced_epoch_gives_each_dataset_the_largest_ones_count():
    """Two datasets of 7 and 3 problems: 14 problems an epoch, 7 of each, the smaller's
    problems 2 or 3 times each; unbalanced, each once."""
    import collections

    import torch

    from services.scorer.train import dataset_of, epoch_order, epoch_size

    keys = [f"data/a:table-to-fridge:{i}" for i in range(7)]
    keys += [f"/x/b:fridge-to-fridge:{i}" for i in range(3)]
    tags = [dataset_of(k) for k in keys]
    assert set(tags) == {"data/a", "/x/b"}
    gen = torch.Generator().manual_seed(0)
    order = epoch_order(tags, True, gen)
    assert len(order) == epoch_size(tags, True) == 14
    by_tag = collections.Counter(tags[i] for i in order)
    assert by_tag == {"data/a": 7, "/x/b": 7}
    counts = collections.Counter(order)
    assert all(counts[i] == 1 for i in range(7))
    assert sorted(counts[i] for i in range(7, 10)) == [2, 2, 3]
    again = epoch_order(tags, True, torch.Generator().manual_seed(0))
    assert again == order  # the generator decides
    plain = epoch_order(tags, False, gen)
    assert sorted(plain) == list(range(10)) and epoch_size(tags, False) == 10


def test_unattempted_plans_join_the_ranking_term_and_nothing_else(tiny_dataset, loadable, tmp_path):
    """A dataset's unattempted plans are kept beside its labelled ones, never as labels;
    with `rank_unattempted` they change what training learns (through the ranking term),
    not what it counts or validates; the option needs a ranking loss to act through."""
    import shutil

    from services.scorer.data import dump_records
    from shared.schemas.dataset import LabelSource

    def unattempted(plan):
        return plan.model_copy(update={"label": None, "source": LabelSource.UNATTEMPTED})

    records = [
        rec.model_copy(update={"plans": rec.plans[:-4] + [unattempted(p) for p in rec.plans[-4:]]})
        for rec in read_records(tiny_dataset)
    ]
    folder = tmp_path / "table-to-fridge"
    dump_records(folder, records)
    # the same problems' crops, cached by `loadable`'s training
    shutil.copytree(tiny_dataset / "cache", folder / "cache")
    examples = examples_from_records(read_records(folder))
    assert all(len(e.unattempted) == 4 for e in examples)
    assert all(len(e.plans) == len(e.labels) == 8 for e in examples)

    plain = train_tiny(folder, tmp_path / "plain.pt", epochs=1, loss="bce+listwise")
    ranked = train_tiny(
        folder, tmp_path / "ranked.pt", epochs=1, loss="bce+listwise", rank_unattempted=2
    )
    assert ranked["train"] == plain["train"] and ranked["val"] == plain["val"]
    assert ranked["train_config"]["rank_unattempted"] == 2
    assert "unattempted_above_mean" in plain["metrics"]  # validation sees them either way
    assert "unattempted_above_mean" not in loadable[1]["metrics"]  # a dataset without any
    a, b = (
        read_checkpoint(tmp_path / "plain.pt")["model"],
        read_checkpoint(tmp_path / "ranked.pt")["model"],
    )
    assert any(not torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="rank_unattempted: needs a ranking loss"):
        train_tiny(folder, tmp_path / "x.pt", epochs=1, rank_unattempted=2)
    with pytest.raises(ValueError, match="rank_unattempted: must be 1 or more"):
        train_tiny(folder, tmp_path / "x.pt", epochs=1, loss="bce+listwise", rank_unattempted=0)


def test_a_windowed_selection_keeps_the_weights_of_the_epoch_it_chose(
    tiny_dataset, tmp_path, monkeypatch
):
    """With `select_window`, an epoch is chosen once the epochs after it are trained, and
    the checkpoint holds that epoch's weights (a copy), not the last ones. The metric is
    made to fall epoch by epoch, so the first epoch is the one kept."""
    from services.scorer import train as training

    falling = iter([(3.0,), (2.0,), (1.0,)])
    monkeypatch.setattr(training, "selection_key", lambda val, select: next(falling))
    out = tmp_path / "windowed.pt"
    progress = train_tiny(tiny_dataset, out, epochs=3, select_window=3, calibrate=False)
    vals = [row["val"] for row in progress["history"]]
    assert progress["best_epoch"] == 1 and progress["metrics"] == vals[0]
    assert len({v["loss"] for v in vals}) == 3  # each epoch's weights are told apart
    examples, crops = training.load_examples([str(tiny_dataset)], 64, progress=False)
    _, val_ex = split_by_problem(examples, *training.split_of(progress["train_config"]))
    metrics = training.evaluate_checkpoint(out, val_ex, crops)
    assert metrics["loss"] == pytest.approx(vals[0]["loss"], rel=1e-6)
