"""Training data: `ProblemRecord` JSON lines (gzip), crops pre-rendered once and cached.

A dataset directory holds `problems.jsonl.gz` (one record per problem, as `pigi generate`
writes). Each problem's crops are rendered once and kept in
`<dataset>/cache/scorer-crops-<size>.npz`, so epochs (and later runs) never re-render.
"""

from __future__ import annotations

import gzip
import hashlib
import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from shared.schemas import Problem, TaskPlan
from shared.schemas.dataset import LabelSource, ProblemRecord, RecordStatus
from shared.schemas.outcome import AttemptStatus


@dataclass
class Example:
    problem: Problem
    key: str  # "<dataset dir>:<problem set>:<seed>", unique across datasets
    plans: list[TaskPlan]
    labels: list[int]
    sources: list[str] = field(default_factory=list)  # LabelSource per plan, when known
    # Per plan: stopped by the opening check before any sampling (costs the planner nothing)
    prechecked: list[bool] = field(default_factory=list)
    # Per plan: the seconds its refinement took (None where it was never refined)
    seconds: list[float | None] = field(default_factory=list)
    # Per plan: the action its refinement failed at (None for a feasible plan, and where no
    # refinement named one: a plan never refined, or an older dataset)
    failed_at: list[int | None] = field(default_factory=list)
    # The candidates the dataset never refined (`LabelSource.UNATTEMPTED`: past the
    # solution's rank + 10 and the length-order baseline's budget). Unlabelled, so no
    # metric reads them; the planner scores them all the same.
    unattempted: list[TaskPlan] = field(default_factory=list)

    def thinned(self, irrelevant: int, rng: np.random.Generator) -> Example:
        """At most `irrelevant` of the plans labelled negative only for touching an object
        the goal does not need (the paper's cheapest, least informative negatives); every
        other plan is kept."""
        cheap = [i for i, s in enumerate(self.sources) if s == LabelSource.IRRELEVANT]
        if len(cheap) <= irrelevant:
            return self
        dropped = set(rng.choice(cheap, size=len(cheap) - irrelevant, replace=False).tolist())
        keep = [i for i in range(len(self.plans)) if i not in dropped]
        return replace(
            self,
            plans=[self.plans[i] for i in keep],
            labels=[self.labels[i] for i in keep],
            sources=[self.sources[i] for i in keep],
            prechecked=[self.prechecked[i] for i in keep] if self.prechecked else [],
            seconds=[self.seconds[i] for i in keep] if self.seconds else [],
            failed_at=[self.failed_at[i] for i in keep] if self.failed_at else [],
        )


def records_file(path: str | Path) -> Path:
    """A dataset's problem records: `problems.jsonl.gz` in its folder, or the file named."""
    path = Path(path)
    return path / "problems.jsonl.gz" if path.is_dir() else path


def read_records(path: str | Path) -> list[ProblemRecord]:
    file = records_file(path)
    opener = gzip.open if file.suffix == ".gz" else open
    with opener(file, "rt") as fh:
        return [ProblemRecord.model_validate_json(line) for line in fh if line.strip()]


def examples_from_records(records: list[ProblemRecord], tag: str = "") -> list[Example]:
    """Problems with at least one labelled plan; unlabelled plans are left out. Of a
    clean-label dataset only the solved problems count: an unsolved one's plans ran out of
    budget or of time, which labels none of them cleanly."""
    out = []
    for rec in records:
        if rec.problem is None:
            continue
        if rec.labels == "refined" and rec.status != RecordStatus.SOLVED:
            continue
        labelled = [p for p in rec.plans if p.label is not None]
        if not labelled:
            continue
        out.append(
            Example(
                problem=rec.problem,
                key=f"{tag}:{rec.problem.problem_set}:{rec.problem.seed}",
                plans=[TaskPlan.parse(p.plan) for p in labelled],
                labels=[int(p.label) for p in labelled],
                sources=[str(p.source) for p in labelled],
                prechecked=[p.outcome == AttemptStatus.PRECHECK for p in labelled],
                seconds=[p.refinement_seconds for p in labelled],
                failed_at=[p.failed_action if p.label == 0 else None for p in labelled],
                unattempted=[
                    TaskPlan.parse(p.plan)
                    for p in rec.plans
                    if p.label is None and p.source == LabelSource.UNATTEMPTED
                ],
            )
        )
    return out


def render_crops(problem: Problem, renderer) -> dict[str, list[np.ndarray]]:
    result = renderer.render_problem(problem)
    return {name: result.crops(name) for name in result.object_names}


def cached_crops(
    dataset: str | Path, examples: list[Example], crop_size: int = 64, progress: bool = False
) -> dict[str, dict[str, list[np.ndarray]]]:
    """Each example's crops by key, rendering only those not yet in the dataset's cache.
    A cached entry is kept only for the problem and the cameras it was rendered from (their
    digest is stored beside it): a seed whose problem changed, a preset whose cameras
    changed (their size, say), or a cache from before digests, is rendered again."""
    from services.renderer import Renderer

    renderer = Renderer(crop_size=crop_size)

    file = Path(dataset) / "cache" / f"scorer-crops-{crop_size}.npz"
    stored: dict[str, np.ndarray] = {}
    if file.exists():
        with np.load(file) as npz:
            stored = {k: npz[k] for k in npz.files}
    out: dict[str, dict[str, list[np.ndarray]]] = {}
    digests: dict[str, str] = {}
    for k, arr in stored.items():
        if k.startswith(_DIGEST):
            digests[k.removeprefix(_DIGEST)] = str(arr)
            continue
        key, name = k.split("|", 1)
        out.setdefault(key, {})[name] = list(arr)
    wanted = {e.key: crop_digest(e.problem, renderer) for e in examples}
    missing = [e for e in examples if e.key not in out or digests.get(e.key) != wanted[e.key]]
    if missing:
        iterator = missing
        if progress:
            from tqdm import tqdm

            iterator = tqdm(missing, desc="rendering crops", unit="problem")
        for ex in iterator:
            out[ex.key] = render_crops(ex.problem, renderer)
            digests[ex.key] = wanted[ex.key]
        arrays = {f"{k}|{n}": np.stack(v) for k, objs in out.items() for n, v in objs.items()}
        arrays |= {f"{_DIGEST}{k}": np.array(d) for k, d in digests.items() if k in out}
        file.parent.mkdir(parents=True, exist_ok=True)
        tmp = file.with_suffix(".tmp.npz")
        np.savez_compressed(tmp, **arrays)
        tmp.replace(file)
    return out


_DIGEST = "digest|"  # cache entries holding the digest each key was rendered from


def crop_digest(problem: Problem, renderer) -> str:
    """sha256 of the problem's JSON and of the cameras `renderer` sees it from."""
    cameras = [c.model_dump_json() for c in renderer.problem_cameras(problem)]
    return hashlib.sha256("\n".join([problem.model_dump_json(), *cameras]).encode()).hexdigest()


def split_by_problem(
    examples: list[Example], val_fraction: float = 0.1, seed: int = 0
) -> tuple[list[Example], list[Example]]:
    """A 9-to-1 split over problems (never over plans, so no scene is in both)."""
    g = torch.Generator().manual_seed(seed)
    order = torch.randperm(len(examples), generator=g).tolist()
    n_val = round(len(examples) * val_fraction) if len(examples) > 1 else 0
    n_val = max(n_val, 1) if len(examples) > 1 and val_fraction > 0 else n_val
    val = [examples[i] for i in order[:n_val]]
    train = [examples[i] for i in order[n_val:]]
    return train, val


def summary(examples: list[Example]) -> dict:
    labels = [lab for e in examples for lab in e.labels]
    return {"problems": len(examples), "plans": len(labels), "positives": int(sum(labels))}


def dump_records(path: str | Path, records: list[ProblemRecord]) -> None:
    """Write records as the gzip JSON lines `read_records` reads (tests, tools)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    with gzip.open(path / "problems.jsonl.gz", "wt") as fh:
        for rec in records:
            fh.write(json.dumps(rec.model_dump(mode="json")) + "\n")
