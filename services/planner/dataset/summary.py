"""A dataset's `summary.json`: counts by status and label, label sources, the paper labels'
measured noise, and what each `pigi recheck` pass changed.

The noise is measured on the labelling pass alone (each plan as `pigi generate` left it,
before any recheck): a recheck chooses its plans by a model's scores, so counting it here
would measure that model, not the paper's procedure.
"""

from __future__ import annotations

import json
import statistics
from collections import Counter
from pathlib import Path

from services.planner.dataset import store
from shared.schemas.dataset import LabelledPlan, LabelSource, ProblemRecord, RecordStatus
from shared.schemas.outcome import AttemptStatus


def as_labelled(plan: LabelledPlan) -> tuple[LabelSource, int | None, AttemptStatus | None]:
    """The plan's source, label and outcome as the labelling pass left them."""
    if plan.rechecks:
        first = plan.rechecks[0]
        return first.source_before, first.label_before, first.outcome_before
    return plan.source, plan.label, plan.outcome


def write_summary(
    directory: Path, records: list[ProblemRecord], last_run: dict | None = None
) -> dict:
    """Write `summary.json` for these records; without `last_run`, the file's is kept."""
    path = Path(directory) / store.SUMMARY
    summary = summarise(records)
    if last_run is None and path.exists():
        last_run = json.loads(path.read_text()).get("last_run")
    if last_run is not None:
        summary["last_run"] = last_run
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def summarise(records: list[ProblemRecord]) -> dict:
    status = Counter(r.status for r in records)
    plans = [p for r in records for p in r.plans]
    labels = Counter(p.label for p in plans)
    labelled = [(*as_labelled(p), p.paper_label) for p in plans]
    refined_negatives = [
        label
        for source, label, _, paper in labelled
        if paper == 0 and source == LabelSource.REFINED
    ]
    seconds = [r.seconds for r in records if r.status != RecordStatus.CRASHED]
    return {
        "problems": len(records),
        "status": {str(k): v for k, v in sorted(status.items())},
        "plans": len(plans),
        "positives": labels.get(1, 0),
        "negatives": labels.get(0, 0),
        "unlabelled": labels.get(None, 0),
        "label_sources": dict(Counter(str(p.source) for p in plans)),
        "refined_outcomes": dict(
            Counter(str(o) for source, _, o, _ in labelled if source == LabelSource.REFINED)
        ),
        "paper_negatives_refined_on_their_own": len(refined_negatives),
        "paper_negatives_that_refined": sum(label == 1 for label in refined_negatives),
        "label_noise": round(
            sum(label == 1 for label in refined_negatives) / len(refined_negatives), 4
        )
        if refined_negatives
        else None,
        "label_noise_by_paper_source": _noise_by_source(records),
        "rechecks": summarise_rechecks(records),
        "seconds_per_problem": {
            "mean": round(statistics.mean(seconds), 2) if seconds else None,
            "median": round(statistics.median(seconds), 2) if seconds else None,
        },
        "seeds": [min(r.seed for r in records), max(r.seed for r in records)] if records else [],
    }


def _noise_by_source(records: list[ProblemRecord]) -> dict:
    """Of the paper's labels that refining each plan on its own revisited, per the source
    the paper's procedure would give: how many, and the share that refined. A plan ranked
    before the solution was attempted and failed in the planner's run; one after it was
    never attempted (irrelevant-object negative, or unlabelled)."""
    counts: dict[str, list[int]] = {}
    for record in records:
        if record.solution is None:
            continue
        rank = next(i for i, p in enumerate(record.plans) if p.plan == record.solution)
        for i, entry in enumerate(record.plans):
            source, label, _ = as_labelled(entry)
            if source != LabelSource.REFINED:
                continue
            if entry.paper_label == 0:
                kind = LabelSource.REFINEMENT_FAILED if i < rank else LabelSource.IRRELEVANT
            else:
                kind = LabelSource.UNATTEMPTED
            tally = counts.setdefault(str(kind), [0, 0])
            tally[0] += 1
            tally[1] += label == 1
    return {
        kind: {"refined_again": n, "feasible": k, "share_feasible": round(k / n, 4)}
        for kind, (n, k) in sorted(counts.items())
    }


def summarise_rechecks(records: list[ProblemRecord]) -> dict:
    """Per pass: plans rechecked, and how many turned positive, by their source before."""
    passes: dict[str, tuple[Counter, Counter]] = {}
    for record in records:
        for plan in record.plans:
            for r in plan.rechecks:
                seen, positive = passes.setdefault(r.name, (Counter(), Counter()))
                seen[str(r.source_before)] += 1
                positive[str(r.source_before)] += r.outcome == AttemptStatus.SUCCESS
    out = {}
    for name, (seen, positive) in sorted(passes.items()):
        n, k = sum(seen.values()), sum(positive.values())
        out[name] = {
            "rechecked": n,
            "turned_positive": k,
            "share_positive": round(k / n, 4) if n else None,
            "by_source_before": {
                src: {"rechecked": c, "turned_positive": positive[src]}
                for src, c in sorted(seen.items())
            },
        }
    return out
