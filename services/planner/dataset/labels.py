"""Labelling one problem: the paper's procedure, and a clean one that refines each plan.

paper: run the batch-sorted planner with the baseline scorer; the solution is positive,
every attempted-and-failed plan negative, plans touching task-irrelevant objects negative,
the rest unlabelled.
refined: then refine, on its own and with fresh samples, every candidate the length-order
baseline ranks up to the solution's rank plus a margin (the plans it tried, and the next
ones it would have tried), and label each by that refinement: a plan is positive when any
refinement of it succeeded and the validator accepted the trajectory, negative when every
one failed. Where the paper's label says negative but a plan refines, the paper's label
was noise. Candidates past the margin keep the paper's labels.
"""

from __future__ import annotations

import time
from dataclasses import replace

from services.planner.batch_sorted import PlannerConfig, plan, validated
from services.planner.refinement.refiner import Refiner
from services.planner.scoring import BaselineScorer
from shared.domain.relations import locate
from shared.schemas import Problem, TaskPlan
from shared.schemas.dataset import LabelledPlan, LabelSource, ProblemRecord, RecordStatus
from shared.schemas.solution import PlanAttempt


def relevant_objects(problem: Problem) -> set[str]:
    """Objects a plan for this goal may need: the goal items and regions, where the items
    start, those regions' fridges and doors, and items that sit in those regions."""
    scene = problem.scene
    regions: set[str] = set()
    relevant: set[str] = set()
    for literal in problem.goal:
        item, target = literal.args
        relevant.add(item)
        regions.add(target)
        start = locate(scene, item)
        if start is not None:
            regions.add(start.name)
    for name in regions:
        relevant.add(name)
        body = scene.region(name).body
        relevant.update(d for d in scene.door_names() if d.startswith(f"{body}::"))
    for item in scene.movable_names():
        where = locate(scene, item)
        if where is not None and where.name in regions:
            relevant.add(item)
    return relevant


def touches_irrelevant(task_plan: TaskPlan, relevant: set[str]) -> bool:
    return any(arg not in relevant for action in task_plan.actions for arg in action.args[:1])


MARGIN = 10  # candidates past the solution's rank refined on their own (--labels refined)


def label_problem(
    problem: Problem, labels: str, config: PlannerConfig, margin: int = MARGIN
) -> ProblemRecord:
    start = time.perf_counter()
    # Plain length order: the paper's labels are defined by it (no failed-prefix demotion),
    # each plan with the whole budget (a plan out of a short first try is no label).
    solution = plan(problem, BaselineScorer(), replace(config, demote=False, first_draws=None))
    stats = solution.statistics
    attempts = {a.plan: a for a in stats.attempts}
    relevant = relevant_objects(problem)
    candidates = _candidates(stats, solution)
    out: list[LabelledPlan] = []
    for skeleton in candidates:
        attempt = attempts.get(skeleton)
        if solution.plan is not None and skeleton == solution.plan.skeleton:
            entry = LabelledPlan(plan=skeleton, label=1, source=LabelSource.SOLUTION)
        elif attempt is not None:
            entry = LabelledPlan(plan=skeleton, label=0, source=LabelSource.REFINEMENT_FAILED)
        elif touches_irrelevant(TaskPlan.parse(skeleton), relevant):
            entry = LabelledPlan(plan=skeleton, label=0, source=LabelSource.IRRELEVANT)
        else:
            entry = LabelledPlan(plan=skeleton, label=None, source=LabelSource.UNATTEMPTED)
        if attempt is not None:
            entry.refinement_seconds = attempt.seconds
            entry.outcome = attempt.status
            entry.reason = None if attempt.success else attempt.reason
            entry.failed_action = None if attempt.success else attempt.failed_action
            entry.colliding = [] if attempt.success else attempt.colliding
        entry.paper_label = entry.label
        out.append(entry)
    if labels == "refined" and solution.plan is not None:
        reach = candidates.index(solution.plan.skeleton) + 1 + margin
        _refine_each(problem, out[:reach], config)
    status = RecordStatus.SOLVED if stats.success else RecordStatus.UNSOLVED
    if not stats.success and config.max_seconds and stats.total_seconds >= config.max_seconds:
        status = RecordStatus.TIMEOUT
    return ProblemRecord(
        problem_set=problem.problem_set,
        seed=problem.seed,
        labels=labels,
        status=status,
        reason=None if stats.success else f"no plan refined in {len(stats.attempts)} attempts",
        problem=problem,
        plans=out,
        solution=solution.plan.skeleton if solution.plan else None,
        seconds=time.perf_counter() - start,
    )


def _candidates(stats, solution) -> list[str]:
    """Every distinct candidate the task planner gave, in the length-order baseline's order:
    the plans it tried first (in the order tried), then the rest in K*'s order, which is
    already by length."""
    seen: dict[str, None] = {}
    for attempt in stats.attempts:
        seen.setdefault(attempt.plan, None)
    for skeleton in stats.candidates:
        seen.setdefault(skeleton, None)
    if solution.plan is not None:
        seen.setdefault(solution.plan.skeleton, None)
    return list(seen)


def _refine_each(problem: Problem, plans: list[LabelledPlan], config: PlannerConfig) -> None:
    """Refine each plan once more, on its own, with samples no planner round used."""
    with Refiner(
        problem, budget=config.budget, seed=config.seed + config.rounds, precheck=config.precheck
    ) as refiner:
        for entry in plans:
            if entry.source == LabelSource.SOLUTION:
                continue  # refined and validated already
            own, record, seconds = refine_alone(refiner, entry.plan)
            # Refinement only ever proves feasibility: one success anywhere makes it positive.
            entry.label = 1 if own or entry.paper_label == 1 else 0
            entry.source = LabelSource.REFINED
            if entry.outcome is None or own:
                entry.outcome = record.status
            entry.refinement_seconds = (entry.refinement_seconds or 0.0) + seconds
            if own:
                entry.reason, entry.failed_action, entry.colliding = None, None, []
            elif entry.reason is None:
                entry.reason, entry.failed_action = record.reason, record.failed_action
                entry.colliding = record.colliding


def refine_alone(refiner: Refiner, skeleton: str) -> tuple[bool, PlanAttempt, float]:
    """One refinement of a plan on its own: whether it refined and the validator accepted
    the trajectory, how it ended, and its seconds."""
    result = refiner.refine(TaskPlan.parse(skeleton))
    record = result.attempt(0.0)
    own = validated(refiner.problem, "labels", result, record) is not None
    return own, record, result.seconds
