"""What demoting plans after a refinement failure is worth, measured on labelled datasets.

Five rules, compared on the same plans in one run, all `FailedSteps` from the planner:
- `prefix`: a plan is demoted when it starts with the actions up to one that failed (the
  first rule, `FailedSteps()` without a task);
- `step`: when it takes an action from a symbolic state where that action failed, however
  the state was reached (`FailedSteps(task, blame=False)`, the rule before blame);
- `blame`: when it takes the failed action with the doors and items the failure blamed as
  they were then (the whole state where it blamed none: `FailedSteps(task, grasp=False,
  frame=False)`);
- `grasp`: `blame`, and a first pick the grasp-fit precheck refused is met by every plan
  that picks the item where it stands for the same next place (the datasets predate that
  precheck and hold no such refusal: it equals `blame` here);
- `frame`: `grasp`, and a blamed pick from a space or place into one keyed on its space's
  own doors too, the planner's rule now.

Each solved problem's clean-labelled plans are walked in the length-order baseline's order,
each failure recorded as it comes. Per rule: the plans it covers, how many of those have a
feasible label (the price of demoting), and the labelled refinement seconds of the covered
infeasible plans (what it can save). Then a replay of the baseline's first pass: plans in
length order, demoted ones after the rest, until the first feasible label; the seconds are
the labels' refinement seconds (`none` is no demotion). Datasets older than the
`failed_action` field give the failed action only in the failure's text; it is read from
there (`action N (...)`), and the blamed parts from its `collisions with ...` or
`shut by ...`; the sampler that ran out is always read from there (`... ran out`).

    python bench/failed_steps.py --out bench/results/failed_steps.json
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
from collections.abc import Callable
from pathlib import Path

from bench_output import emit
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.planner.dataset.store import read
from services.planner.failed_steps import FailedSteps
from shared.domain.symbolic import Task, ground
from shared.schemas import TaskPlan
from shared.schemas.dataset import LabelledPlan, LabelSource, ProblemRecord, RecordStatus
from shared.schemas.outcome import AttemptStatus, Sampler

SETS = ("table-to-fridge", "fridge-to-fridge")
RULES: dict[str, Callable[[Task], FailedSteps | None]] = {
    "none": lambda task: None,
    "prefix": lambda task: FailedSteps(),
    "step": lambda task: FailedSteps(task, blame=False),
    "blame": lambda task: FailedSteps(task, grasp=False, frame=False),
    "grasp": lambda task: FailedSteps(task, frame=False),
    "frame": lambda task: FailedSteps(task),
}
Walk = list[tuple[TaskPlan, LabelledPlan]]
_ACTION = re.compile(r"\w+: action (\d+) ")
_PARTS = re.compile(r"(?:collisions with|shut by) ([\w:, ]+)")
_SAMPLER = re.compile(r"\): ([\w ]+?) ran out")


def failed_action(entry: LabelledPlan) -> int | None:
    if entry.failed_action is not None:
        return entry.failed_action
    match = _ACTION.match(entry.reason or "")
    return int(match.group(1)) if match else None


def colliding(entry: LabelledPlan) -> list[str]:
    if entry.colliding:
        return entry.colliding
    match = _PARTS.search(entry.reason or "")
    return [part.strip() for part in match.group(1).split(",")] if match else []


def sampler(entry: LabelledPlan) -> Sampler | None:
    match = _SAMPLER.search(entry.reason or "")
    return Sampler(match.group(1)) if match and match.group(1) in set(Sampler) else None


def labelled(record: ProblemRecord) -> Walk:
    """The clean-labelled plans, in the length-order baseline's order."""
    sources = (LabelSource.REFINED, LabelSource.SOLUTION)
    plans = [(TaskPlan.parse(e.plan), e) for e in record.plans if e.source in sources]
    return sorted(plans, key=lambda pe: len(pe[0]))  # stable: the record's order in a length


def record_failure(failed: FailedSteps, task_plan: TaskPlan, entry: LabelledPlan) -> None:
    if entry.label == 0:
        status = entry.outcome or AttemptStatus.FAILURE
        failed.record(task_plan, status, failed_action(entry), colliding(entry), sampler(entry))


def coverage(walk: Walk, failed: FailedSteps) -> dict:
    covered = positives = 0
    seconds = 0.0
    for task_plan, entry in walk:
        if failed.covers(task_plan):
            covered += 1
            positives += entry.label == 1
            seconds += (entry.refinement_seconds or 0.0) * (entry.label == 0)
        record_failure(failed, task_plan, entry)
    return {"covered": covered, "covered_feasible": positives, "covered_infeasible_s": seconds}


def sum_until_feasible(walk: Walk) -> float:
    seconds = 0.0
    for _, entry in walk:
        seconds += entry.refinement_seconds or 0.0
        if entry.label == 1:
            break
    return seconds


def first_pass(walk: Walk, failed: FailedSteps | None) -> float:
    """Labelled seconds refined until the first feasible plan, demoted plans last."""
    if failed is None:
        return sum_until_feasible(walk)
    seconds, deferred = 0.0, []
    for task_plan, entry in walk:
        if failed.covers(task_plan):
            deferred.append((task_plan, entry))
            continue
        seconds += entry.refinement_seconds or 0.0
        if entry.label == 1:
            return seconds
        record_failure(failed, task_plan, entry)
    # The set-aside plans as the planner takes them: each one's place decided when its turn
    # comes, the fewest failures met first.
    while deferred:
        i = min(range(len(deferred)), key=lambda j: (failed.failures(deferred[j][0]), j))
        task_plan, entry = deferred.pop(i)
        seconds += entry.refinement_seconds or 0.0
        if entry.label == 1:
            return seconds
        record_failure(failed, task_plan, entry)
    return seconds


def measure(path: Path) -> dict:
    records = [r for r in read(path) if r.status == RecordStatus.SOLVED and r.problem]
    # Each problem's plans and grounding, once for every rule (each rule walks twice, on
    # fresh FailedSteps: its first pass and its coverage).
    # The datasets' plans came from K* on the domain without the grasp-fit fact (a plan it
    # forbids would keep only its prefixes), so the rules are compared on that domain.
    problems = [
        (labelled(r), ground(r.problem, grasp_fit=False))
        for r in tqdm(records, desc=path.name, leave=False)
    ]
    rules: dict[str, dict] = {}
    for name, make in RULES.items():
        times, totals = [], {"covered": 0, "covered_feasible": 0, "covered_infeasible_s": 0.0}
        for walk, task in problems:
            times.append(first_pass(walk, make(task)))
            failed = make(task)
            if failed is not None:
                for key, value in coverage(walk, failed).items():
                    totals[key] += value
        entry = {
            "first_pass_mean_s": round(statistics.mean(times), 3),
            "first_pass_median_s": round(statistics.median(times), 3),
        }
        if name != "none":
            entry |= {
                "covered": totals["covered"],
                "covered_feasible": totals["covered_feasible"],
                "covered_feasible_share": round(
                    totals["covered_feasible"] / max(totals["covered"], 1), 4
                ),
                "covered_infeasible_s": round(totals["covered_infeasible_s"], 1),
            }
        rules[name] = entry
    plans = sum(len(walk) for walk, _ in problems)
    return {"problems": len(records), "labelled_plans": plans, "rules": rules}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data", help="folder holding one dataset folder per set")
    parser.add_argument("--out", help="where to write the JSON")
    args = parser.parse_args()
    sets = {name: measure(Path(args.data) / name) for name in SETS}
    emit({"sets": sets}, args.out)


if __name__ == "__main__":
    main()
