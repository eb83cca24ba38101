"""Top-k task planning with IBM's K* planner (the `kstar-planner` wheel).

K* enumerates plans in ascending cost. We deduplicate, check every plan against the Python
grounding, and keep the first k (asking for more when duplicates leave fewer). The domains
are written so that no two grounded operators of one action apply in the same state (their
goal guard and disjunctions exclude each other), so K* finds each skeleton once and k are
asked for. Orders of consecutive pulls are kept apart: they commute symbolically but not
geometrically (a partly open door can block its neighbour's handle). `canonical` sorts such runs, for callers that
want one skeleton per set of pulls.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from kstar_planner import planners
from kstar_planner.driver import returncodes

from shared.domain.pddl import domain_path, problem_to_pddl
from shared.domain.symbolic import ground
from shared.domain.symbols import from_pddl
from shared.schemas import Action, ActionName, Problem, TaskPlan

OVERSAMPLE = 1  # plans asked of K* per plan wanted; more only if duplicates appear
TIMEOUT_CODES = {
    returncodes.SEARCH_PLAN_FOUND_AND_OUT_OF_TIME,
    returncodes.SEARCH_PLAN_FOUND_AND_OUT_OF_MEMORY_AND_TIME,
    returncodes.TRANSLATE_OUT_OF_TIME,
    returncodes.SEARCH_OUT_OF_TIME,
    returncodes.SEARCH_OUT_OF_MEMORY_AND_TIME,
}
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


def _run_kstar(
    domain: Path, problem: Path, k: int, timeout: float | None, workdir: Path
) -> tuple[list, bool]:
    """Run the K* driver in `workdir`: it writes scratch files (`found_plans/`) into its
    working directory, so two planners sharing one would trip over each other."""
    plans_file = workdir / "plans.json"
    plans_file.unlink(missing_ok=True)
    search = (
        f"kstar(lmcut(), k={k}, find_unordered_plans=false, dump_plan_files=false, "
        f"json_file_to_dump={plans_file})"
    )
    args = [str(domain), str(problem)]
    if timeout:
        args = ["--overall-time-limit", f"{max(1, int(timeout))}s", *args]
    # Pulls are never needed symbolically; keep the translator from pruning them away.
    args += ["--translate-options", "--keep-unimportant-variables", "--search-options"]
    args += ["--search", search]
    done = subprocess.run(
        [
            sys.executable,
            "-B",
            "-m",
            "kstar_planner.driver.main",
            *planners.default_build_args,
            *args,
        ],
        capture_output=True,
        text=True,
        cwd=workdir,
    )
    timed_out = done.returncode in TIMEOUT_CODES or "search::time limit" in done.stdout
    plans = []
    if plans_file.is_file() and plans_file.stat().st_size > 0:
        plans = json.loads(plans_file.read_text())["plans"]
    if not plans and not timed_out and done.stderr.strip():
        raise TaskPlanningError(f"K* failed: {done.stderr.strip().splitlines()[-1]}")
    return plans, timed_out


def plan_topk(
    problem: Problem, k: int = 100, timeout: float | None = 30.0, grasp_fit: bool = True
) -> TaskPlans:
    """Up to `k` distinct task plans for `problem`, shortest first. `grasp_fit` False: the
    domain without the items no side grasp carries through a front (`baseline-paper`)."""
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    task = ground(problem, grasp_fit)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pigi-kstar-") as tmp:
        problem_file = Path(tmp) / "problem.pddl"
        problem_file.write_text(problem_to_pddl(problem, grasp_fit))
        asked = OVERSAMPLE * k
        for _ in range(MAX_ROUNDS):
            raw, timed_out = _run_kstar(
                domain_path(problem), problem_file, asked, timeout, Path(tmp)
            )
            plans = _distinct(raw, task)
            # No more plans than these: K* gave fewer than asked, and none is cut off below.
            exhausted = len(raw) < asked and not timed_out and len(plans) <= k
            if len(plans) >= k or exhausted or timed_out:
                break
            asked *= 2
    plans.sort(key=len)  # stable: K*'s order within a length is kept
    return TaskPlans(plans=plans[:k], seconds=time.perf_counter() - start, exhausted=exhausted)


def _distinct(raw: list[dict], task) -> list[TaskPlan]:
    seen: set[str] = set()
    plans: list[TaskPlan] = []
    for entry in raw:
        # Pull orders are kept: symbolically consecutive pulls commute, geometrically they do
        # not (a partly open door can block its neighbour's handle, so only one order works).
        plan = TaskPlan(actions=tuple(_action(a) for a in entry["actions"]))
        if plan.skeleton in seen:
            continue
        if not task.solves(plan):
            raise TaskPlanningError(f"K* plan does not solve the grounded task: {plan}")
        seen.add(plan.skeleton)
        plans.append(plan)
    return plans
