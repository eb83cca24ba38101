"""Train PIGINet on labelled datasets: BCE with positive weight and/or a ranking loss over
each problem's plans; the checkpoint kept is the best by a validation planning metric.

Batches are groups of problems with all their labelled plans, so each object image is
encoded (and augmented) once per batch. The split is 9-to-1 by problem. Every random
choice (split, shuffling, augmentation, init-literal dropping, dropout, weights) is drawn
from generators seeded by `TrainConfig.seed`.
"""

from __future__ import annotations

import copy
import math
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from services.scorer import calibration
from services.scorer.augment import Augment
from services.scorer.batch import Item, collate_for, step_targets
from services.scorer.checkpoint import save_checkpoint
from services.scorer.data import (
    Example,
    cached_crops,
    examples_from_records,
    read_records,
    records_file,
    split_by_problem,
    summary,
)
from services.scorer.features import ProblemFeatures, Vocabulary, featurize_for, plan_tokens
from services.scorer.loss_names import check as check_loss
from services.scorer.loss_names import ranking_of
from services.scorer.losses import cost_gains, total_loss
from services.scorer.metrics import SELECTABLE, Ranked, classification, planning
from services.scorer.model import PigiConfig, PigiNet, bce_loss, shuffled_tags, step_loss
from services.scorer.selection import EpochSelection, selection_key
from services.scorer.vocab import sentence_embeddings


def pick_device(name: str = "auto") -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


@dataclass
class TrainConfig:
    datasets: list[str]
    out: str
    epochs: int = 30
    batch_problems: int = 8
    lr: float = 5e-4
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    val_fraction: float = 0.1
    seed: int = 0
    # The train/validation split's seed (None: `seed`): models that differ only in their
    # initialisation and draws share it, so their validation problems are the same.
    split_seed: int | None = None
    augment: bool = True
    device: str = "auto"
    progress: bool = True
    max_minutes: float | None = None
    threads: int | None = None  # torch CPU threads; None keeps torch's default
    # The validation metric that picks the kept checkpoint (ties: fewer infeasible plans
    # before a feasible one, AUROC, then loss). A planning metric by default: a score is
    # there to order a problem's plans, and a classifier that is accurate at 0.5 can still
    # put an infeasible plan first.
    select: str = "top1"
    # The selected metric averaged over this many epochs around each (odd; 1: each epoch
    # alone). See `selection.py`.
    select_window: int = 1
    loss: str = "bce"  # or a ranking loss over each problem's plans (loss_names.LOSSES)
    rank_weight: float = 1.0  # the ranking term's weight in "bce+<ranking>"
    # Leave the plans the opening check refuses (no sampling, no cost to the planner) out of
    # the ranking term, so it ranks feasible plans above the infeasible ones that cost time.
    rank_sampled: bool = False
    # Ask the ranking term for the feasible plans that refine fastest: each feasible plan of
    # a problem counts (fastest seconds / its seconds) ** cost_power (0: all alike).
    cost_power: float = 0.0
    # Keep at most this many "irrelevant object" negatives per training problem (None: all,
    # as the paper). Validation always keeps every label.
    irrelevant_per_problem: int | None = None
    # Each epoch, every dataset's training problems as many times as the largest dataset's
    # (the smaller ones' drawn again at random), so one model trained on sets of unequal
    # size is not trained mostly for the larger.
    balance_datasets: bool = False
    # Validate and keep an exponential moving average of the weights (this decay per step)
    # instead of the last step's weights; None: the weights as trained.
    ema: float | None = None
    # Beside the plan's score, train a head on each plan token to say whether the plan
    # refines up to that action, from the labels' failing actions, with this weight (0:
    # none). The paper's labels say only that a plan failed; ours say where.
    step_weight: float = 0.0
    # Each step, up to this many of each training problem's unattempted plans (drawn anew)
    # join its ranking term, below every plan labelled feasible; BCE and the step head never
    # see them (None: none, as validation). The planner scores every candidate K* gives,
    # and a model that never saw the ones past the labelled ranks can put them first.
    rank_unattempted: int | None = None
    # When training ends, fit the kept model's calibration on its training problems, so its
    # scores are odds (`calibration.py`); validation's metrics are then the calibrated ones.
    calibrate: bool = True
    model: dict = field(default_factory=dict)  # PigiConfig overrides (d_model, no_* ...)


def load_examples(
    datasets: list[str], crop_size: int, progress: bool
) -> tuple[list[Example], dict[str, dict]]:
    examples, crops = [], {}
    for ds in datasets:
        exs = examples_from_records(read_records(ds), tag=str(Path(ds)))
        crops.update(cached_crops(ds, exs, crop_size, progress=progress))
        examples += exs
    return examples, crops


def dataset_of(key: str) -> str:
    """The dataset directory of an example's key ("<dataset dir>:<problem set>:<seed>")."""
    return key.rsplit(":", 2)[0]


def epoch_size(tags: list[str], balance: bool) -> int:
    """How many problems one epoch trains on (`epoch_order`)."""
    if not balance or not tags:
        return len(tags)
    counts = Counter(tags)
    return max(counts.values()) * len(counts)


def epoch_order(tags: list[str], balance: bool, gen: torch.Generator) -> list[int]:
    """One epoch's training problems (indices into `tags`, each problem's dataset), in a
    random order. `balance`: each dataset's problems as many times as the largest
    dataset's: all of a smaller one's, then again in fresh random orders, cut where the
    count is met, so its problems' counts differ by one at most."""
    if not balance:
        return torch.randperm(len(tags), generator=gen).tolist()
    groups: dict[str, list[int]] = {}
    for i, tag in enumerate(tags):
        groups.setdefault(tag, []).append(i)
    most = max((len(g) for g in groups.values()), default=0)
    chosen: list[int] = []
    for group in groups.values():
        passes = -(-most // len(group))
        draws = torch.cat([torch.randperm(len(group), generator=gen) for _ in range(passes)])
        chosen += [group[i] for i in draws[:most].tolist()]
    return [chosen[i] for i in torch.randperm(len(chosen), generator=gen).tolist()]


def _items(ex: Example, feats: ProblemFeatures, vocab: Vocabulary) -> list[Item]:
    prechecked = ex.prechecked or [False] * len(ex.plans)
    seconds = ex.seconds or [None] * len(ex.plans)
    failed_at = ex.failed_at or [None] * len(ex.plans)
    return [
        Item(feats, plan_tokens(p, vocab, feats), float(lab), pre, sec, fail)
        for p, lab, pre, sec, fail in zip(
            ex.plans, ex.labels, prechecked, seconds, failed_at, strict=True
        )
    ]


def _unattempted(ex: Example, feats: ProblemFeatures, vocab: Vocabulary) -> list[Item]:
    """The problem's unattempted plans as unlabelled items."""
    return [Item(feats, plan_tokens(p, vocab, feats)) for p in ex.unattempted]


def _drawn(items: list[Item], n: int | None, gen: torch.Generator) -> list[Item]:
    """Up to `n` of `items`, drawn with `gen` (all of them when there are fewer; none
    when `n` is None, without a draw)."""
    if not n or not items:
        return []
    if len(items) <= n:
        return items
    return [items[i] for i in torch.randperm(len(items), generator=gen)[:n].tolist()]


def _by_dataset(examples: list[Example], groups: list, datasets: list[str]) -> dict[str, list]:
    """Validation groups per dataset (`dataset_of` each example's key)."""
    out: dict[str, list] = {ds: [] for ds in datasets}
    named = {str(Path(ds)): ds for ds in reversed(datasets)}  # the first of a repeated dir
    for ex, grp in zip(examples, groups, strict=True):
        if (ds := named.get(dataset_of(ex.key))) is not None:
            out[ds].append(grp)
    return out


@torch.no_grad()
def group_scores(
    model: PigiNet,
    groups: list[list[Item]],
    device,
    batch_problems: int = 32,
    logits_only: bool = False,
) -> tuple[list[list[float]], float]:
    """Each group's plans scored by `model` as validation scores them (`batch_problems`
    problems a batch, init literals dropped by a generator seeded 0), and the loss summed
    over the plans. With `logits_only`, the network's logits instead of the scores (its
    calibration not applied)."""
    model.eval()
    g = torch.Generator().manual_seed(0)
    scores: list[list[float]] = []
    loss_sum = 0.0
    for i in range(0, len(groups), batch_problems):
        chunk = groups[i : i + batch_problems]
        items = [it for grp in chunk for it in grp]
        batch = collate_for(model.config, items, generator=g)
        batch = {k: v.to(device) for k, v in batch.items()}
        logits, loss = model(batch, batch.get("labels"))  # none for unlabelled plans
        out = logits if logits_only else model.calibration.probabilities(logits)
        chunk_scores = out.cpu().tolist() if items else []
        start = 0
        for grp in chunk:
            scores.append(chunk_scores[start : start + len(grp)])
            start += len(grp)
        if loss is not None:
            loss_sum += float(loss) * len(items)
    return scores, loss_sum


def evaluate(
    model: PigiNet,
    groups: list[list[Item]],
    device,
    batch_problems: int = 32,
    unattempted: list[list[Item]] | None = None,
) -> dict:
    """Validation metrics of `groups` (each problem's labelled plans); with `unattempted`
    (each problem's unlabelled plans, in the same order), also how many of those the
    model's order would refine first (`metrics.unattempted_above`)."""
    scores, loss_sum = group_scores(model, groups, device, batch_problems)
    extra = [[] for _ in groups]
    if unattempted is not None and any(unattempted):
        extra, _ = group_scores(model, unattempted, device, batch_problems)
    per_problem = [
        Ranked(
            scores=s,
            labels=[int(it.label) for it in grp],
            lengths=[len(it.plan) for it in grp],
            prechecked=[it.prechecked for it in grp],
            seconds=[it.seconds for it in grp],
            unattempted=u,
        )
        for s, grp, u in zip(scores, groups, extra, strict=True)
    ]
    labels = [y for r in per_problem for y in r.labels]
    out = classification([v for s in scores for v in s], labels) if labels else {}
    out.update(planning(per_problem))
    out["loss"] = loss_sum / max(len(labels), 1)
    return out


def fit_calibration(
    model: PigiNet,
    train_groups: list[list[Item]],
    val_groups: list[list[Item]],
    val_unattempted: list[list[Item]],
    device,
) -> tuple[dict, dict]:
    """Fit `model`'s calibration on its training problems' labelled plans (`calibration.py`)
    and set it. Returns the record (the fit, and validation's classification before and
    after it) and validation's metrics with it."""
    scores, _ = group_scores(model, train_groups, device, logits_only=True)
    labels = [int(it.label) for grp in train_groups for it in grp]
    before = evaluate(model, val_groups, device, unattempted=val_unattempted)
    model.calibration = calibration.fit(
        np.array([v for s in scores for v in s]), np.array(labels), len(train_groups)
    )
    after = evaluate(model, val_groups, device, unattempted=val_unattempted)
    shown = ("accuracy", "balanced_accuracy", "log_loss")
    record = {
        **model.calibration.to_dict(),
        "validation": {
            "before": {k: before[k] for k in shown if k in before},
            "after": {k: after[k] for k in shown if k in after},
        },
    }
    return record, after


def weight_average(model: PigiNet, decay: float | None):
    """An exponential moving average of `model`'s weights (and buffers), `decay` per step,
    or None. Its `module` is a PigiNet to validate and save; it averages the draws of the
    last steps at no cost to scoring, where an ensemble pays for each member."""
    if decay is None:
        return None
    from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

    return AveragedModel(model, multi_avg_fn=get_ema_multi_avg_fn(decay), use_buffers=True)


def _metrics_by_dataset(
    model: PigiNet,
    examples: list[Example],
    groups: list[list[Item]],
    unattempted: list[list[Item]],
    datasets: list[str],
    device,
) -> dict[str, dict]:
    """`evaluate` per dataset (`_by_dataset`); {} for a dataset with no problems here."""
    paired = list(zip(groups, unattempted, strict=True))
    return {
        ds: evaluate(model, [g for g, _ in mine], device, unattempted=[u for _, u in mine])
        if mine
        else {}
        for ds, mine in _by_dataset(examples, paired, datasets).items()
    }


def evaluate_checkpoint(path: str | Path, examples: list[Example], crops: dict) -> dict:
    """A saved model's metrics on labelled examples it may never have seen (as `evaluate`)."""
    model, groups, device = _loaded_groups(path, examples, crops)
    return evaluate(model, groups, device)


def _loaded_groups(path: str | Path, examples: list[Example], crops: dict) -> tuple:
    """A saved model (or ensemble), the examples featurised as it was trained, its device."""
    from services.scorer.checkpoint import load_model

    device = pick_device()
    model, _ = load_model(path, device)
    vocab = Vocabulary(model.config.words)
    c = model.config
    groups = [
        _items(
            e,
            featurize_for(c, e.problem, crops[e.key], vocab, e.key),
            vocab,
        )
        for e in examples
    ]
    return model, groups, device


def split_of(train_config: dict) -> tuple[float, int]:
    """The validation fraction and split seed of a training config (`asdict(TrainConfig)`,
    as a model's progress records it): `split_seed`, else `seed`."""
    seed = train_config.get("split_seed")
    return train_config["val_fraction"], train_config["seed"] if seed is None else seed


def training_split(blob: dict, field_name: str) -> tuple[list[str], float, int]:
    """The datasets, validation fraction and split seed a checkpoint's model was trained on
    (an ensemble's members must share theirs); errors name `field_name`."""
    progress = blob.get("progress", {})
    records = progress.get("members") or [progress]
    if any("train_config" not in r or "datasets" not in r for r in records):
        raise ValueError(f"{field_name}: a checkpoint without its training record")
    splits = {(tuple(r["datasets"]), split_of(r["train_config"])) for r in records}
    if len(splits) > 1:
        raise ValueError(
            f"{field_name}: the members were validated on other problems (train them with "
            "one --split-seed and the same --dataset)"
        )
    ((datasets, (fraction, seed)),) = splits
    return list(datasets), fraction, seed


def _calibrated(
    blob: dict,
    model: PigiNet,
    train_groups: list[list[Item]],
    val_ex: list[Example],
    val_groups: list[list[Item]],
    val_unattempted: list[list[Item]],
    datasets: list[str],
    device,
) -> None:
    """Fit `model`'s calibration (`fit_calibration`) and put it in its checkpoint's `blob`,
    with its record and validation's calibrated metrics in the progress record."""
    record, metrics = fit_calibration(model, train_groups, val_groups, val_unattempted, device)
    blob["calibration"] = model.calibration.to_dict()
    blob["progress"].update(calibration=record, metrics=metrics)
    if len(datasets) > 1:
        blob["progress"]["metrics_by_dataset"] = _metrics_by_dataset(
            model, val_ex, val_groups, val_unattempted, datasets, device
        )


def calibrate_saved(path: str | Path, out: str | Path, field_name: str = "--model") -> dict:
    """Fit a saved model's (or ensemble's) calibration on the training problems of its own
    split (every label), and write it to `out` with validation's metrics under it. Returns
    the blob written; errors name `field_name`."""
    from services.scorer.checkpoint import read_checkpoint, write_checkpoint

    try:
        blob = read_checkpoint(path)
    except ValueError as err:
        raise ValueError(f"{field_name}: {err}") from None
    datasets, fraction, seed = training_split(blob, field_name)
    for dataset in datasets:
        if not records_file(dataset).is_file():
            raise ValueError(f"{field_name}: trained on {dataset}, which is not here (no records)")
    examples, crops = load_examples(datasets, blob["config"]["crop_size"], progress=True)
    train_ex, val_ex = split_by_problem(examples, fraction, seed)
    model, groups, device = _loaded_groups(path, train_ex + val_ex, crops)
    train_groups, val_groups = groups[: len(train_ex)], groups[len(train_ex) :]
    vocab = Vocabulary(model.config.words)
    extra = [_unattempted(e, g[0].feats, vocab) for e, g in zip(val_ex, val_groups, strict=True)]
    _calibrated(blob, model, train_groups, val_ex, val_groups, extra, datasets, device)
    write_checkpoint(out, blob)
    return blob


def train(cfg: TrainConfig, examples: list[Example] | None = None, crops=None) -> dict:
    """Train and write the best checkpoint to cfg.out; returns the final progress record."""
    selection: EpochSelection[tuple[dict, PigiNet]] = EpochSelection(cfg.select_window)
    if cfg.select not in SELECTABLE:
        raise ValueError(
            f"select: unknown metric {cfg.select!r}; choose one of {', '.join(SELECTABLE)}"
        )
    check_loss(cfg.loss)
    if cfg.ema is not None and not 0.0 < cfg.ema < 1.0:
        raise ValueError(f"ema: the decay per step must be between 0 and 1, got {cfg.ema}")
    if cfg.step_weight < 0:
        raise ValueError(f"step_weight: must be 0 or more, got {cfg.step_weight}")
    if cfg.rank_unattempted is not None:
        if cfg.rank_unattempted < 1:
            raise ValueError(f"rank_unattempted: must be 1 or more, got {cfg.rank_unattempted}")
        if ranking_of(cfg.loss) is None:
            raise ValueError(f"rank_unattempted: needs a ranking loss, not {cfg.loss!r}")
    start = time.perf_counter()
    torch.manual_seed(cfg.seed)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    device = pick_device(cfg.device)
    model_cfg = PigiConfig(**cfg.model)
    model_cfg.step_head = model_cfg.step_head or cfg.step_weight > 0
    if examples is None:
        examples, crops = load_examples(cfg.datasets, model_cfg.crop_size, cfg.progress)
    if not examples:
        raise ValueError(f"no labelled problems in {cfg.datasets}")
    first = next(iter(crops[examples[0].key].values()))
    model_cfg.n_cameras = len(first)
    model_cfg.crop_size = first[0].shape[0]
    vocab = Vocabulary(model_cfg.words)
    feats = {
        e.key: featurize_for(model_cfg, e.problem, crops[e.key], vocab, e.key) for e in examples
    }
    train_ex, val_ex = split_by_problem(examples, *split_of(asdict(cfg)))
    every_train_ex = train_ex  # every label: what the calibration is fitted on
    if cfg.irrelevant_per_problem is not None:
        thin = np.random.default_rng([cfg.seed, 7])
        train_ex = [e.thinned(cfg.irrelevant_per_problem, thin) for e in train_ex]
    train_groups = [_items(e, feats[e.key], vocab) for e in train_ex]
    unattempted = [
        _unattempted(e, feats[e.key], vocab) if cfg.rank_unattempted else [] for e in train_ex
    ]
    val_groups = [_items(e, feats[e.key], vocab) for e in val_ex]
    val_unattempted = [_unattempted(e, feats[e.key], vocab) for e in val_ex]
    n_pos = sum(sum(e.labels) for e in train_ex)
    n_neg = sum(len(e.labels) for e in train_ex) - n_pos
    pos_weight = n_neg / n_pos if n_pos else 1.0

    model = PigiNet(model_cfg)
    model.text_table.copy_(torch.from_numpy(sentence_embeddings(model_cfg.words)))
    model.to(device)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    averaged = weight_average(model, cfg.ema)
    tags = [dataset_of(e.key) for e in train_ex]
    per_epoch = epoch_size(tags, cfg.balance_datasets)
    steps_per_epoch = math.ceil(per_epoch / cfg.batch_problems)
    total = max(cfg.epochs * steps_per_epoch, 1)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: 0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(s / total, 1.0)))
    )
    gen = torch.Generator().manual_seed(cfg.seed + 1)
    augment = Augment() if cfg.augment and model_cfg.use_images else None
    history: list[dict] = []
    progress = {
        "train": summary(train_ex),
        "val": summary(val_ex),
        "pos_weight": pos_weight,
        "datasets": list(cfg.datasets),
        "train_config": {k: v for k, v in asdict(cfg).items() if k != "model"},
        "device": str(device),
    }

    def keep(row: dict, weights: PigiNet) -> None:
        """Write `row`'s epoch, now the best, as the checkpoint."""
        progress.update(best_epoch=row["epoch"], metrics=row.get("val", {}), history=history)
        progress["seconds"] = row["seconds"]
        if len(cfg.datasets) > 1 and val_groups:
            progress["metrics_by_dataset"] = _metrics_by_dataset(
                weights, val_ex, val_groups, val_unattempted, cfg.datasets, device
            )
        save_checkpoint(cfg.out, weights, progress)

    epochs = range(cfg.epochs)
    bar = None
    if cfg.progress:
        from tqdm import tqdm

        epochs = bar = tqdm(epochs, desc="training", unit="epoch")
    # The time cap is checked before each step: a slow epoch is cut short where the cap
    # falls, and what it trained is validated (one validation past the cap, not an epoch).
    deadline = start + cfg.max_minutes * 60 if cfg.max_minutes is not None else math.inf
    for epoch in epochs:
        model.train()
        order = epoch_order(tags, cfg.balance_datasets, gen)
        losses, step_losses = [], []
        for i in range(0, len(order), cfg.batch_problems):
            if (history or losses) and time.perf_counter() > deadline:
                break  # (a run trains one step at least)
            chosen = order[i : i + cfg.batch_problems]
            drawn = [_drawn(unattempted[j], cfg.rank_unattempted, gen) for j in chosen]
            groups = [train_groups[j] + more for j, more in zip(chosen, drawn, strict=True)]
            items = [it for grp in groups for it in grp]
            batch = collate_for(model_cfg, items, generator=gen)
            if model_cfg.object_ids:
                batch["slots"] = shuffled_tags(batch["slots"], model_cfg.max_objects, gen)
            batch = {k: v.to(device) for k, v in batch.items()}
            if augment is not None:
                crops_t = batch["crops"].permute(0, 1, 4, 2, 3).float() / 255.0
                o, n_cam = crops_t.shape[:2]
                flat = augment(crops_t.reshape(o * n_cam, *crops_t.shape[2:]), gen)
                batch["crops"] = flat.reshape(crops_t.shape)
            labels = torch.tensor([it.label or 0.0 for it in items], device=device)
            known = torch.tensor([it.label is not None for it in items], device=device)
            logits, _, hidden = model(batch, return_hidden=True)
            bce = bce_loss(logits[known], labels[known], pos_weight)
            sizes = [len(grp) for grp in groups]
            exclude = (
                torch.tensor([it.prechecked for it in items], device=device)
                if cfg.rank_sampled
                else None
            )
            gain = (
                torch.tensor(
                    cost_gains(
                        [it.seconds for it in items],
                        [int(it.label or 0) for it in items],
                        sizes,
                        cfg.cost_power,
                    ),
                    device=device,
                )
                if cfg.cost_power
                else None
            )
            loss = total_loss(cfg.loss, logits, labels, sizes, bce, cfg.rank_weight, exclude, gain)
            if cfg.step_weight:
                step_term = step_loss(model, hidden, step_targets(items).to(device))
                loss = loss + cfg.step_weight * step_term
                step_losses.append(float(step_term.detach()))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
            opt.step()
            sched.step()
            if averaged is not None:
                averaged.update_parameters(model)
            losses.append(float(loss.detach()))
        if not losses and time.perf_counter() > deadline:
            break  # the cap fell before this epoch's first step: nothing new to validate
        row = {"epoch": epoch + 1, "train_loss": float(np.mean(losses)) if losses else 0.0}
        if step_losses:
            row["train_step_loss"] = float(np.mean(step_losses))
        if len(losses) < steps_per_epoch:
            row["steps"] = len(losses)  # cut short by the time cap (of steps_per_epoch)
        kept = model if averaged is None else averaged.module
        if val_groups:
            row["val"] = evaluate(kept, val_groups, device, unattempted=val_unattempted)
            key = selection_key(row["val"], cfg.select)
        else:
            key = (-row["train_loss"],)
        row["seconds"] = time.perf_counter() - start
        history.append(row)
        # A decision that comes epochs later needs the weights as they were.
        won = selection.add(key, (row, kept if selection.immediate else copy.deepcopy(kept)))
        if won is not None:
            keep(*won)
        if bar is not None:
            val = row.get("val", {})
            bar.set_postfix(
                loss=f"{row['train_loss']:.3f}",
                acc=f"{val.get('accuracy', float('nan')):.3f}",
                f1=f"{val.get('f1', float('nan')):.3f}",
            )
        if time.perf_counter() > deadline:
            break
    won = selection.finish()
    if won is not None:
        keep(*won)
    progress.update(history=history, epochs_run=len(history))
    progress["total_seconds"] = time.perf_counter() - start
    # keep the best weights, but record the whole history in the file
    from services.scorer.checkpoint import read_checkpoint

    blob = read_checkpoint(cfg.out)
    blob["progress"]["history"] = history
    blob["progress"]["epochs_run"] = len(history)
    fitted_on = [y for e in every_train_ex for y in e.labels]
    if cfg.calibrate and val_groups and 0 < sum(fitted_on) < len(fitted_on):
        from services.scorer.checkpoint import load_model

        kept, _ = load_model(cfg.out, device)
        labelled = (
            train_groups
            if every_train_ex is train_ex
            else [_items(e, feats[e.key], vocab) for e in every_train_ex]
        )
        _calibrated(blob, kept, labelled, val_ex, val_groups, val_unattempted, cfg.datasets, device)
    blob["progress"]["total_seconds"] = time.perf_counter() - start
    torch.save(blob, cfg.out)
    return blob["progress"]
