"""Validation metrics: the planner's (how many infeasible plans it would refine before a
feasible one, in the model's order), and binary classification at 0.5 with AUROC."""

from __future__ import annotations

import numpy as np

# Validation metrics that can pick the kept checkpoint (pigi train --select), and whether
# higher is better. The planner's metrics come first: they are what a score is for.
SELECTABLE = {
    "top1": True,
    "infeasible_before_mean": False,
    "balanced_accuracy": True,
    "auroc": True,
    "accuracy": True,
    "f1": True,
}

# One validation problem: its labelled plans' scores, labels and lengths (actions).
Group = tuple[list[float], list[int], list[int]]


def auroc(scores: np.ndarray, labels: np.ndarray) -> float:
    scores, labels = np.asarray(scores, float), np.asarray(labels, int)
    pos, neg = scores[labels == 1], scores[labels == 0]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    order = np.argsort(np.concatenate([pos, neg]), kind="mergesort")
    ranks = np.empty(len(order))
    allv = np.concatenate([pos, neg])[order]
    # average ranks for ties
    i = 0
    while i < len(allv):
        j = i
        while j + 1 < len(allv) and allv[j + 1] == allv[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    rank_pos = ranks[: len(pos)].sum()
    return float((rank_pos - len(pos) * (len(pos) + 1) / 2.0) / (len(pos) * len(neg)))


def classification(scores, labels, threshold: float = 0.5) -> dict[str, float]:
    scores, labels = np.asarray(scores, float), np.asarray(labels, int)
    pred = scores > threshold
    tp = int(np.sum(pred & (labels == 1)))
    fp = int(np.sum(pred & (labels == 0)))
    fn = int(np.sum(~pred & (labels == 1)))
    tn = int(np.sum(~pred & (labels == 0)))
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    tnr = tn / (tn + fp) if tn + fp else 0.0
    return {
        "accuracy": (tp + tn) / max(len(labels), 1),
        "balanced_accuracy": (recall + tnr) / 2,
        "precision": precision,
        "recall": recall,
        "f1": f1,
        "auroc": auroc(scores, labels),
        "tpr": recall,
        "tnr": tnr,
        "n": len(labels),
    }


def infeasible_before(group: Group) -> int | None:
    """The infeasible plans the planner refines before its first feasible one when it
    follows the model's order (score descending, ties shorter first, as
    `batch_sorted._ordered`); None when the problem has no feasible labelled plan."""
    scores, labels, lengths = group
    order = sorted(range(len(scores)), key=lambda i: (-scores[i], lengths[i], i))
    for rank, i in enumerate(order):
        if labels[i] == 1:
            return rank
    return None


def planning(groups: list[Group]) -> dict[str, float]:
    """Over the problems with a feasible labelled plan: top-1 (the first plan refined is
    feasible), and the mean and median count of infeasible plans refined before one is."""
    counts = [c for c in map(infeasible_before, groups) if c is not None]
    if not counts:
        nan = float("nan")
        return {"top1": nan, "infeasible_before_mean": nan, "infeasible_before_median": nan}
    return {
        "top1": float(np.mean([c == 0 for c in counts])),
        "infeasible_before_mean": float(np.mean(counts)),
        "infeasible_before_median": float(np.median(counts)),
    }
