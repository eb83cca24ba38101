"""`pigi generate`: label many problems in worker processes, resumably.

Each problem runs in a fresh worker process (so its labels do not depend on what the
worker did before, and a crash takes only that problem with it). Finished records are
appended as they arrive; a rerun skips seeds already in the file. A problem that raises,
kills its worker or runs out of time is recorded with its reason, and the run goes on.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import time
import traceback
from collections import Counter
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset import store
from services.planner.dataset.labels import MARGIN, label_problem
from services.planner.problems import generate_problem
from shared.schemas.dataset import LabelSource, ProblemRecord, RecordStatus


@dataclass(frozen=True)
class GenerateConfig:
    problem_set: str
    labels: str = "paper"  # or "refined"
    planner: PlannerConfig = field(
        default_factory=lambda: PlannerConfig.from_options(max_seconds=300.0)
    )
    margin: int = MARGIN  # --labels refined: candidates past the solution's rank
    workers: int = 2  # 0 runs every problem in this process (tests, debugging)


def label_one(config: GenerateConfig, seed: int) -> ProblemRecord:
    try:
        problem = generate_problem(config.problem_set, seed)
        record = label_problem(problem, config.labels, config.planner, config.margin)
    except Exception as err:  # recorded, never dropped: the run goes on
        last = traceback.format_exception_only(err)[-1].strip()
        record = ProblemRecord(
            problem_set=config.problem_set,
            seed=seed,
            labels=config.labels,
            status=RecordStatus.CRASHED,
            reason=last,
        )
    return record.model_copy(update={"code_version": code_version()})


def is_stale(record: ProblemRecord) -> bool:
    """Whether the record's problem differs from the one its seed generates today."""
    if record.problem is None:
        return False
    return record.problem != generate_problem(record.problem_set, record.seed)


def code_version() -> str:
    try:
        done = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parent,
            timeout=5,
        )
        return done.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def generate(
    config: GenerateConfig,
    seeds: list[int],
    out: Path,
    progress: bool = True,
    retry: frozenset[RecordStatus] = frozenset(),
    stale: bool = False,
) -> dict:
    """Label the seeds not yet in `out`. Seeds whose record has a status in `retry` (a
    timeout under a loaded machine, a crash) are taken out of the file and labelled again;
    with `stale`, so are those whose stored problem is no longer the one the generator
    makes for the seed (the generator changed since)."""
    out = Path(out)
    records = list(store.read(out))
    if retry or stale:
        again = set(seeds)

        def relabel(r: ProblemRecord) -> bool:
            if r.problem_set != config.problem_set or r.seed not in again:
                return False
            return r.status in retry or (stale and is_stale(r))

        keep = [r for r in records if not relabel(r)]
        if len(keep) < len(records):
            store.rewrite(out, keep)
        records = keep
    done = {r.seed for r in records if r.problem_set == config.problem_set}
    todo = [s for s in seeds if s not in done]
    start = time.perf_counter()
    bar = tqdm(
        total=len(todo), desc=f"{config.problem_set} ({config.labels})", disable=not progress
    )
    if config.workers == 0:
        for seed in todo:
            store.append(out, label_one(config, seed))
            bar.update()
    else:
        _run_pool(config, todo, out, bar)
    bar.close()
    summary = summarise(list(store.read(out)))
    summary["last_run"] = {
        "seeds_requested": len(seeds),
        "seeds_done_before": len(seeds) - len(todo),
        "wall_seconds": round(time.perf_counter() - start, 1),
        "workers": config.workers,
        "labels": config.labels,
        "code_version": code_version(),
    }
    (out / store.SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _run_pool(config: GenerateConfig, todo: list[int], out: Path, bar) -> None:
    pending = list(todo)
    while pending:
        with ProcessPoolExecutor(config.workers, max_tasks_per_child=1) as pool:
            running = {
                pool.submit(label_one, config, seed): seed for seed in pending[: config.workers]
            }
            queue = pending[config.workers :]
            try:
                while running:
                    finished, _ = wait(running, return_when=FIRST_COMPLETED)
                    for future in finished:
                        seed = running.pop(future)
                        store.append(out, future.result())
                        pending.remove(seed)
                        bar.update()
                        if queue:
                            nxt = queue.pop(0)
                            running[pool.submit(label_one, config, nxt)] = nxt
            except BrokenProcessPool:
                # A worker died (a segfault, the OOM killer): record what it was running.
                for seed in running.values():
                    store.append(
                        out,
                        ProblemRecord(
                            problem_set=config.problem_set,
                            seed=seed,
                            labels=config.labels,
                            status=RecordStatus.CRASHED,
                            reason="worker process died",
                            code_version=code_version(),
                        ),
                    )
                    pending.remove(seed)
                    bar.update()


def summarise(records: list[ProblemRecord]) -> dict:
    status = Counter(r.status for r in records)
    plans = [p for r in records for p in r.plans]
    labels = Counter(p.label for p in plans)
    paper_negative = [p for p in plans if p.paper_label == 0]
    refined_negatives = [p for p in paper_negative if p.source == LabelSource.REFINED]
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
            Counter(str(p.outcome) for p in plans if p.source == LabelSource.REFINED)
        ),
        "paper_negatives_refined_on_their_own": len(refined_negatives),
        "paper_negatives_that_refined": sum(p.label == 1 for p in refined_negatives),
        "label_noise": round(
            sum(p.label == 1 for p in refined_negatives) / len(refined_negatives), 4
        )
        if refined_negatives
        else None,
        "label_noise_by_paper_source": _noise_by_source(records),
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
            if entry.source != LabelSource.REFINED:
                continue
            if entry.paper_label == 0:
                kind = LabelSource.REFINEMENT_FAILED if i < rank else LabelSource.IRRELEVANT
            else:
                kind = LabelSource.UNATTEMPTED
            tally = counts.setdefault(str(kind), [0, 0])
            tally[0] += 1
            tally[1] += entry.label == 1
    return {
        kind: {"refined_again": n, "feasible": k, "share_feasible": round(k / n, 4)}
        for kind, (n, k) in sorted(counts.items())
    }
