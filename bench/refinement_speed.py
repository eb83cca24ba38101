"""Refinement speed with and without the refiner's two shortcuts, on the same plans.

- `reach`: arm motions check only the bodies within the arm's reach of its base pose
  (`CollisionChecker.in_reach`); without it, every body at every step.
- `stall`: an IK seed whose round ends over `STALL_DISTANCE` from the target is given up;
  without it, every seed gets all its rounds.

Refinement depends only on (problem, plan, seed), so both configurations refine exactly
the same plans. The plans are those the Baseline tries on each problem (its first round).
Each plan is refined under both, in alternating order, in one process, so machine noise
hits both alike. `reach` never changes an outcome (the skipped bodies are out of reach);
`stall` may, and the count of plans whose outcome or draw count changed is reported.

    python bench/refinement_speed.py --seeds 8 --out bench/results/refinement_speed.json
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_output import emit

from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.problems import generate_problem
from services.planner.refinement import kinematics
from services.planner.refinement.collision import CollisionChecker
from services.planner.refinement.refiner import Refiner
from services.planner.scoring import BaselineScorer
from shared.schemas import TaskPlan

SETS = ("table-to-fridge", "fridge-to-fridge")
CONFIGS = ("with-shortcuts", "without")


@contextmanager
def shortcuts(on: bool) -> Iterator[None]:
    """The refiner as it is (`on`), or with both shortcuts undone."""
    if on:
        yield
        return
    stall, in_reach = kinematics.STALL_DISTANCE, CollisionChecker.in_reach
    kinematics.STALL_DISTANCE = math.inf
    CollisionChecker.in_reach = lambda self, attachment=None: tuple(self.world.body_ids.values())
    try:
        yield
    finally:
        kinematics.STALL_DISTANCE, CollisionChecker.in_reach = stall, in_reach


def tried_plans(problem_set: str, seed: int, max_seconds: float) -> tuple[object, list[TaskPlan]]:
    problem = generate_problem(problem_set, seed)
    solution = plan(problem, BaselineScorer(), PlannerConfig.from_options(max_seconds=max_seconds))
    plans = list(dict.fromkeys(a.plan for a in solution.statistics.attempts))
    return problem, [TaskPlan.parse(p) for p in plans]


def measure(problem, plans: list[TaskPlan], flip: bool) -> list[dict]:
    rows = []
    with Refiner(problem) as refiner:
        for i, task_plan in enumerate(plans):
            row: dict = {"plan": task_plan.skeleton}
            order = CONFIGS if (i + flip) % 2 == 0 else tuple(reversed(CONFIGS))
            for name in order:
                with shortcuts(name == CONFIGS[0]):
                    result = refiner.refine(task_plan)
                row[name] = {
                    "status": str(result.status),
                    "draws": result.attempts,
                    "seconds": round(result.seconds, 4),
                }
            rows.append(row)
    return rows


def summarise(rows: list[dict]) -> dict:
    total = {name: sum(r[name]["seconds"] for r in rows) for name in CONFIGS}
    changed = [
        r for r in rows
        if (r[CONFIGS[0]]["status"], r[CONFIGS[0]]["draws"])
        != (r[CONFIGS[1]]["status"], r[CONFIGS[1]]["draws"])
    ]  # fmt: skip
    success = [r for r in rows if r[CONFIGS[0]]["status"] == r[CONFIGS[1]]["status"] == "success"]
    return {
        "plans": len(rows),
        "plans_whose_outcome_changed": len(changed),
        "seconds": {name: round(v, 2) for name, v in total.items()},
        "ratio_total": round(total[CONFIGS[0]] / total[CONFIGS[1]], 3),
        "successful_plans": len(success),
        "median_seconds_per_successful_refinement": {
            name: round(statistics.median(r[name]["seconds"] for r in success), 3)
            for name in CONFIGS
        } if success else None,
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--sets", nargs="+", default=list(SETS))
    parser.add_argument("--max-seconds", type=float, default=60.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    from services.planner.dataset.generate import code_version

    result: dict = {
        "code": code_version(),
        "seeds": args.seeds,
        "configs": list(CONFIGS),
        "sets": {},
    }
    for problem_set in args.sets:
        rows = []
        for seed in tqdm(range(args.seeds), desc=problem_set):
            problem, plans = tried_plans(problem_set, seed, args.max_seconds)
            rows += measure(problem, plans, flip=bool(seed % 2))
        result["sets"][problem_set] = summarise(rows)
    emit(result, args.out)


if __name__ == "__main__":
    main()
