"""Top-k task planning with IBM's K* planner (the `kstar-planner` wheel).

K* enumerates plans in ascending cost. We ask for more than k because two plans that
differ only in the order of consecutive pulls are one skeleton for us (as the paper's
forbid-search, which forbids sets of actions); we canonicalise, deduplicate, check every
plan against the Python grounding, and keep the first k.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from kstar_planner import planners

from shared.domain.pddl import domain_path, problem_to_pddl
from shared.domain.symbolic import ground
from shared.domain.symbols import from_pddl
from shared.schemas import Action, ActionName, Problem, TaskPlan

OVERSAMPLE = 3
MAX_ROUNDS = 4


class TaskPlanningError(RuntimeError):
    pass


@dataclass(frozen=True)
class TaskPlans:
    plans: list[TaskPlan]
    seconds: float
    exhausted: bool  # K* found fewer plans than asked: there are no more


def _action(text: str) -> Action:
    name, *args = text.split()
    name = ActionName(name.lower())
    keep = 2 if name == ActionName.PLACE else 1
    return Action(name=name, args=tuple(from_pddl(a) for a in args[:keep]))


def canonical(plan: TaskPlan) -> TaskPlan:
    """Sort each run of consecutive pulls: they commute, so any order is the same skeleton."""
    out: list[Action] = []
    run: list[Action] = []
    for action in plan.actions:
        if action.name == ActionName.PULL:
            run.append(action)
            continue
        out += sorted(run, key=lambda a: a.args)
        run = []
        out.append(action)
    out += sorted(run, key=lambda a: a.args)
    return TaskPlan(actions=tuple(out))


def _run_kstar(domain: Path, problem: Path, k: int, timeout: float | None) -> tuple[list, bool]:
    search = (
        f"kstar(lmcut(), k={k}, find_unordered_plans=false, dump_plan_files=false, "
        "json_file_to_dump=PLANS_JSON_NAME)"
    )
    args = [str(domain), str(problem)]
    if timeout:
        args = ["--overall-time-limit", f"{max(1, int(timeout))}s", *args]
    # Pulls are never needed symbolically; keep the translator from pruning them away.
    args += ["--translate-options", "--keep-unimportant-variables", "--search-options"]
    args += ["--search", search]
    result = planners.run_planner(args)
    if not result.get("plans") and not result.get("timeout_triggered"):
        error = result.get("planner_error", "").strip().splitlines()
        if error:
            raise TaskPlanningError(f"K* failed: {error[-1]}")
    return result.get("plans", []), bool(result.get("timeout_triggered"))


def plan_topk(problem: Problem, k: int = 100, timeout: float | None = 30.0) -> TaskPlans:
    """Up to `k` distinct task plans for `problem`, shortest first."""
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    task = ground(problem)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pigi-kstar-") as tmp:
        problem_file = Path(tmp) / "problem.pddl"
        problem_file.write_text(problem_to_pddl(problem))
        asked = OVERSAMPLE * k
        for _ in range(MAX_ROUNDS):
            raw, timed_out = _run_kstar(domain_path(), problem_file, asked, timeout)
            plans = _distinct(raw, task)
            exhausted = len(raw) < asked and not timed_out
            if len(plans) >= k or exhausted or timed_out:
                break
            asked *= 2
    plans.sort(key=len)  # stable: K*'s order within a length is kept
    return TaskPlans(plans=plans[:k], seconds=time.perf_counter() - start, exhausted=exhausted)


def _distinct(raw: list[dict], task) -> list[TaskPlan]:
    seen: set[str] = set()
    plans: list[TaskPlan] = []
    for entry in raw:
        plan = canonical(TaskPlan(actions=tuple(_action(a) for a in entry["actions"])))
        if plan.skeleton in seen:
            continue
        if not task.solves(plan):
            raise TaskPlanningError(f"K* plan does not solve the grounded task: {plan}")
        seen.add(plan.skeleton)
        plans.append(plan)
    return plans
