"""Binary classification metrics at threshold 0.5, and AUROC (rank statistic)."""

from __future__ import annotations

import numpy as np

# Validation metrics that can pick the kept checkpoint (pigi train --select).
SELECTABLE = ("balanced_accuracy", "auroc", "top1", "accuracy", "f1")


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


def top1(groups: list[tuple[list[float], list[int]]]) -> float:
    """Of the problems with a feasible plan among their labelled ones, the fraction where a
    feasible plan scores highest: how often the planner's first refinement would succeed."""
    hits = [
        float(labels[int(np.argmax(scores))] == 1)
        for scores, labels in groups
        if any(labels) and scores
    ]
    return float(np.mean(hits)) if hits else float("nan")
