"""`pigi recheck`: refine once more, on their own, the plans a scorer ranks first (or the
negatives whose refinement gave up with draws unspent, or the plans never refined).

A clean label rests on one refinement of each plan, and refinement only ever proves
feasibility: a plan that failed once may refine with other samples, a `timeout` may have
been the machine's load, and plans past the labelling margin keep the paper's labels (a
third of its irrelevant-object negatives on table-to-fridge refine). The negatives that
matter most are those a model puts first: a planner refines them first, and validation
top-1 counts them. This pass scores each solved problem's candidates, takes the first
`top` in the planner's order (score descending, shorter first), and refines each that is
not already positive once more with fresh samples (`seed`; the labelling pass used the
planner's seed plus its rounds). A plan the opening check refused is left alone: that
check is deterministic. A success (the validator accepting the trajectory) makes the plan
positive; a plan that had only the paper's label, or none, takes the recheck's outcome.
Every recheck is kept with the plan (`LabelledPlan.rechecks`: the pass, its outcome and
the label before it), so the labelling pass's own numbers stay measurable.

With `unspent`, no scorer chooses: the pass refines every negative whose latest try (its
refinement, or the last recheck of it) ended `failure`, a search that gave up with draws
left. Before `Budget.first_action_draws`, a
plan's first action gave up after `samples_per_action` draws, so a plan whose first
action needed more failed that way with most of its budget unspent; today's refiner
spends the whole budget there, and a failed plan ends `timeout`.

With `unattempted`, no scorer chooses either: the pass refines every plan the labelling
left unrefined (`LabelSource.UNATTEMPTED`, past the solution's rank + 10 and the
length-order baseline's budget). The planner scores those plans too, and validation cannot
see them; once refined they are ordinary labels (a precheck's refusal included: it is
deterministic, so a plan it refuses is infeasible). About 33,000 on fridge-to-fridge:
hours, resumable.

Resumable: each problem's result is appended to `rechecks.jsonl` in the dataset directory
as it finishes; the records are rewritten from that journal at the end (idempotently: a
pass already applied to a plan is not applied twice), and a rerun of the same pass skips
the problems it holds.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from pydantic import BaseModel, ConfigDict
from tqdm import tqdm

from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset import store
from services.planner.dataset.labels import refine_alone
from services.planner.dataset.pool import run_isolated
from services.planner.dataset.summary import write_summary
from services.planner.refinement.refiner import Refiner
from services.planner.scoring import Scorer
from shared.schemas import Problem, TaskPlan
from shared.schemas.dataset import (
    LabelledPlan,
    LabelSource,
    ProblemRecord,
    Recheck,
    RecordStatus,
)
from shared.schemas.outcome import AttemptStatus

JOURNAL = "rechecks.jsonl"


class Selection(StrEnum):
    """Which plans of each solved problem a pass refines."""

    TOP = "top"  # a scorer's first `top` plans that a recheck can change (`chosen`)
    UNSPENT = "unspent"  # the negatives whose latest try gave up with draws left (`unspent`)
    UNATTEMPTED = "unattempted"  # the plans the labelling never refined (`unattempted`)


@dataclass(frozen=True)
class RecheckConfig:
    name: str  # the pass, kept with every recheck it makes (which scorer, which seed)
    top: int = 3  # the first plans of each problem under the scorer's order
    seed: int = 4  # refinement samples; the labelling pass used 3 (seed 0 + 3 rounds)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    workers: int = 2  # 0 runs every problem in this process (tests, debugging)
    # The scorer's first `top`, or (no scorer needed) the negatives that gave up with draws
    # unspent, or the plans never refined (see the module doc)
    select: Selection = Selection.TOP


class PlanCheck(BaseModel):
    model_config = ConfigDict(extra="forbid")

    plan: str
    outcome: AttemptStatus  # `success` only when the validator accepted the trajectory
    seconds: float
    reason: str | None = None
    failed_action: int | None = None
    colliding: list[str] = []

    @property
    def success(self) -> bool:
        return self.outcome == AttemptStatus.SUCCESS


class ProblemCheck(BaseModel):
    """One journal line: a problem's rechecked plans under one pass."""

    model_config = ConfigDict(extra="forbid")

    name: str
    problem_set: str
    seed: int
    checks: list[PlanCheck] = []
    error: str | None = None  # the pass failed on this problem (nothing applied)


def chosen(record: ProblemRecord, scores: list[float], top: int) -> list[str]:
    """The plans among the scorer's first `top` that a recheck can change: not positive,
    and not refused by the (deterministic) opening check."""
    lengths = [len(TaskPlan.parse(p.plan).actions) for p in record.plans]
    order = sorted(range(len(record.plans)), key=lambda i: (-scores[i], lengths[i]))
    return [
        record.plans[i].plan
        for i in order[:top]
        if record.plans[i].label != 1 and record.plans[i].outcome != AttemptStatus.PRECHECK
    ]


def unspent(record: ProblemRecord) -> list[str]:
    """The negatives whose latest try (their refinement, or the last recheck of it) gave
    up with draws unspent: one that has spent its budget since is not taken again, so a
    second pass with other draws does not refine the first pass's plans once more."""
    return [p.plan for p in record.plans if p.label == 0 and _latest(p) == AttemptStatus.FAILURE]


def unattempted(record: ProblemRecord) -> list[str]:
    """The plans the labelling never refined, and no pass since."""
    return [
        p.plan
        for p in record.plans
        if p.source == LabelSource.UNATTEMPTED and p.label is None and not p.rechecks
    ]


def _latest(plan: LabelledPlan) -> AttemptStatus | None:
    """How the plan's latest try ended: its last recheck's, else its refinement's."""
    return plan.rechecks[-1].outcome if plan.rechecks else plan.outcome


def check_plans(problem: Problem, plans: list[str], config: RecheckConfig) -> ProblemCheck:
    """Refine each plan on its own (in a worker process)."""
    entry = ProblemCheck(name=config.name, problem_set=problem.problem_set, seed=problem.seed)
    try:
        with Refiner(
            problem,
            budget=config.planner.budget,
            seed=config.seed,
            precheck=config.planner.precheck,
        ) as refiner:
            for skeleton in plans:
                own, record, seconds = refine_alone(refiner, skeleton)
                entry.checks.append(
                    PlanCheck(
                        plan=skeleton,
                        outcome=record.status,
                        seconds=seconds,
                        reason=None if own else record.reason,
                        failed_action=None if own else record.failed_action,
                        colliding=[] if own else record.colliding,
                    )
                )
    except Exception as err:  # recorded, never dropped: the pass goes on
        entry.checks = []
        entry.error = traceback.format_exception_only(err)[-1].strip()
    return entry


def read_journal(directory: Path) -> list[ProblemCheck]:
    path = Path(directory) / JOURNAL
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        if line.strip():
            try:
                out.append(ProblemCheck.model_validate_json(line))
            except ValueError:
                continue  # a line cut short by an interrupted run
    return out


def _append(directory: Path, entry: ProblemCheck) -> None:
    with (Path(directory) / JOURNAL).open("a") as sink:
        sink.write(entry.model_dump_json() + "\n")


def apply(records: list[ProblemRecord], journal: list[ProblemCheck]) -> list[ProblemRecord]:
    """The records with every journalled recheck applied once (see the module doc)."""
    by_problem: dict[tuple[str, int], list[ProblemCheck]] = {}
    for entry in journal:
        by_problem.setdefault((entry.problem_set, entry.seed), []).append(entry)
    out = []
    for record in records:
        entries = by_problem.get((record.problem_set, record.seed), [])
        if entries:
            record = record.model_copy(deep=True)
            plans = {p.plan: p for p in record.plans}
            for entry in entries:
                for check in entry.checks:
                    if check.plan in plans:
                        _apply_one(plans[check.plan], entry.name, check)
        out.append(record)
    return out


def _apply_one(plan: LabelledPlan, name: str, check: PlanCheck) -> None:
    if any(r.name == name for r in plan.rechecks):
        return
    plan.rechecks.append(
        Recheck(
            name=name,
            outcome=check.outcome,
            seconds=check.seconds,
            label_before=plan.label,
            source_before=plan.source,
            outcome_before=plan.outcome,
        )
    )
    never_refined = plan.label is None or plan.source == LabelSource.IRRELEVANT
    if check.success:
        plan.label, plan.source, plan.outcome = 1, LabelSource.REFINED, check.outcome
        plan.reason, plan.failed_action, plan.colliding = None, None, []
        plan.refinement_seconds = (plan.refinement_seconds or 0.0) + check.seconds
    elif never_refined:
        plan.label, plan.source, plan.outcome = 0, LabelSource.REFINED, check.outcome
        plan.reason, plan.failed_action = check.reason, check.failed_action
        plan.colliding = check.colliding
        plan.refinement_seconds = check.seconds


def recheck(
    config: RecheckConfig, directory: Path, scorer: Scorer | None, progress: bool = True
) -> dict:
    """Run the pass over a dataset directory; returns its counts (also in summary.json).
    The scorer chooses the plans of a `Selection.TOP` pass; the others need none (None)."""
    if scorer is None and config.select == Selection.TOP:
        raise ValueError("recheck: a scorer chooses the plans of a top pass")
    directory = Path(directory)
    records = list(store.read(directory))
    done = {(e.problem_set, e.seed) for e in read_journal(directory) if e.name == config.name}
    todo: dict[tuple[str, int], tuple] = {}
    for record in tqdm(records, desc=f"scoring ({config.name})", disable=not progress):
        key = (record.problem_set, record.seed)
        if record.status != RecordStatus.SOLVED or record.problem is None or key in done:
            continue
        if config.select == Selection.UNSPENT:
            plans = unspent(record)
        elif config.select == Selection.UNATTEMPTED:
            plans = unattempted(record)
        else:
            parsed = [TaskPlan.parse(p.plan) for p in record.plans]
            plans = chosen(record, scorer.score(record.problem, parsed), config.top)
        if plans:
            todo[key] = (record.problem, plans, config)
        else:
            _append(directory, ProblemCheck(name=config.name, problem_set=key[0], seed=key[1]))
    bar = tqdm(total=len(todo), desc=f"rechecking ({config.name})", disable=not progress)

    def finished(key, entry: ProblemCheck) -> None:
        _append(directory, entry)
        bar.update()

    def died(key) -> None:
        error = "worker process died"
        finished(key, ProblemCheck(name=config.name, problem_set=key[0], seed=key[1], error=error))

    if config.workers == 0:
        for key, args in todo.items():
            finished(key, check_plans(*args))
    else:
        run_isolated(check_plans, todo, config.workers, finished, died)
    bar.close()
    records = apply(records, read_journal(directory))
    store.rewrite(directory, records)
    summary = write_summary(directory, records)
    return summary["rechecks"].get(config.name, {})
