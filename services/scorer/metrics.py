"""Validation metrics: the planner's (how many infeasible plans it would refine before a
feasible one, in the model's order, and the labelled seconds that refining them and it
takes; how many never-refined plans it would refine first), and binary classification at
0.5 with AUROC."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.scorer.calibration import log_loss

# Validation metrics that can pick the kept checkpoint (pigi train --select), and whether
# higher is better. The planner's metrics come first: they are what a score is for.
SELECTABLE = {
    "top1": True,
    "infeasible_before_mean": False,
    "sampled_top1": True,
    "sampled_infeasible_before_mean": False,
    "refine_seconds_mean": False,
    "balanced_accuracy": True,
    "auroc": True,
    "accuracy": True,
    "f1": True,
}


@dataclass(frozen=True)
class Ranked:
    """One validation problem's labelled plans: scores, labels, lengths (actions), and
    which plans the opening check refuses before sampling (the planner pays nothing for
    those; empty when unknown)."""

    scores: list[float]
    labels: list[int]
    lengths: list[int]
    prechecked: list[bool] = field(default_factory=list)
    seconds: list[float | None] = field(default_factory=list)  # refinement's, when known
    # The scores of the problem's unattempted plans (never refined, so unlabelled): the
    # planner scores them too, and any above the first feasible plan it refines first.
    unattempted: list[float] = field(default_factory=list)

    def order(self) -> list[int]:
        """The planner's order: score descending, ties shorter first (as
        `batch_sorted._ordered`)."""
        return sorted(range(len(self.scores)), key=lambda i: (-self.scores[i], self.lengths[i], i))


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
        "log_loss": log_loss(scores, labels),
        "n": len(labels),
    }


def infeasible_before(group: Ranked, sampled_only: bool = False) -> int | None:
    """The infeasible plans the planner refines before its first feasible one when it
    follows the model's order; with `sampled_only`, only those the opening check lets
    through to sampling (what costs time). None when no labelled plan is feasible."""
    count = 0
    for i in group.order():
        if group.labels[i] == 1:
            return count
        if not (sampled_only and group.prechecked and group.prechecked[i]):
            count += 1
    return None


def refine_seconds(group: Ranked) -> float | None:
    """The labelled refinement seconds of the plans the planner refines in the model's order,
    up to and including the first feasible one: its first pass, in the labels' times. A
    plan never refined (a label without a refinement) counts as the problem's mean refined
    infeasible plan. None when no plan is feasible or no seconds are known."""
    if not group.seconds or 1 not in group.labels:
        return None
    failed = [
        s for s, y in zip(group.seconds, group.labels, strict=True) if s is not None and not y
    ]
    unknown = float(np.mean(failed)) if failed else 0.0
    total = 0.0
    for i in group.order():
        total += unknown if group.seconds[i] is None else group.seconds[i]
        if group.labels[i] == 1:
            return total
    return None


def unattempted_above(group: Ranked) -> int | None:
    """How many of the problem's unattempted plans score above its first feasible plan in
    the model's order (the planner would refine them before it); None when no labelled
    plan is feasible."""
    first = next((i for i in group.order() if group.labels[i] == 1), None)
    if first is None:
        return None
    return sum(u > group.scores[first] for u in group.unattempted)


def planning(groups: list[Ranked]) -> dict[str, float]:
    """Over the problems with a feasible labelled plan: top-1 (the first plan refined is
    feasible), the mean and median count of infeasible plans refined before one is, and
    the same for the plans that reach sampling (`sampled_*`: the planner's real cost, as
    the opening check refuses the others in milliseconds), and the seconds of refinement
    that order takes (`refine_seconds_*`, a feasible plan's own time included)."""
    out: dict[str, float] = {}
    nan = float("nan")
    for prefix, sampled in (("", False), ("sampled_", True)):
        counts = [c for g in groups if (c := infeasible_before(g, sampled)) is not None]
        out[f"{prefix}top1"] = float(np.mean([c == 0 for c in counts])) if counts else nan
        out[f"{prefix}infeasible_before_mean"] = float(np.mean(counts)) if counts else nan
        out[f"{prefix}infeasible_before_median"] = float(np.median(counts)) if counts else nan
    seconds = [s for g in groups if (s := refine_seconds(g)) is not None]
    out["refine_seconds_mean"] = float(np.mean(seconds)) if seconds else nan
    out["refine_seconds_median"] = float(np.median(seconds)) if seconds else nan
    if any(g.unattempted for g in groups):  # what the labelled plans alone cannot show
        above = [c for g in groups if (c := unattempted_above(g)) is not None]
        out["unattempted_above_mean"] = float(np.mean(above)) if above else nan
        out["unattempted_first"] = float(
            np.mean([bool(g.unattempted) and max(g.unattempted) > max(g.scores) for g in groups])
        )
    return out
