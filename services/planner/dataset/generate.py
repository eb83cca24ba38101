"""`pigi generate`: label many problems in worker processes, resumably.

Each problem runs in a fresh worker process (so its labels do not depend on what the
worker did before, and a crash takes only that problem with it). Finished records are
appended as they arrive; a rerun skips seeds already in the file. A problem that raises,
kills its worker or runs out of time is recorded with its reason, and the run goes on.
"""

from __future__ import annotations

import subprocess
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset import store
from services.planner.dataset.labels import MARGIN, label_problem
from services.planner.dataset.pool import run_isolated
from services.planner.dataset.summary import write_summary
from services.planner.problems import generate_problem
from shared.schemas.dataset import ProblemRecord, RecordStatus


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
    last_run = {
        "seeds_requested": len(seeds),
        "seeds_done_before": len(seeds) - len(todo),
        "wall_seconds": round(time.perf_counter() - start, 1),
        "workers": config.workers,
        "labels": config.labels,
        "code_version": code_version(),
    }
    return write_summary(out, list(store.read(out)), last_run)


def _run_pool(config: GenerateConfig, todo: list[int], out: Path, bar) -> None:
    def done(seed: int, record: ProblemRecord) -> None:
        store.append(out, record)
        bar.update()

    def died(seed: int) -> None:
        crashed = ProblemRecord(
            problem_set=config.problem_set,
            seed=seed,
            labels=config.labels,
            status=RecordStatus.CRASHED,
            reason="worker process died",
            code_version=code_version(),
        )
        done(seed, crashed)

    run_isolated(label_one, {seed: (config, seed) for seed in todo}, config.workers, done, died)
