"""Refinement speed with and without the refiner's shortcuts, on the same plans.

- `reach`: arm motions check only the bodies within the arm's reach of its base pose
  (`CollisionChecker.in_reach`); without it, every body at every step.
- `boxes`: a distance query is made only where the two sides' bounding boxes meet
  (`collision.boxes_meet`); without it, every pair is queried.
- `stall`: an IK seed whose round ends over `STALL_DISTANCE` from the target is given up;
  without it, every seed gets all its rounds.
- `hand`: the free hand is tried at a grasp and along its approach line before any IK
  (`CollisionChecker.hand_free`); without it, IK is solved for every grasp.

Three configurations: all shortcuts, all but `hand` (the newest), and none.

Refinement depends only on (problem, plan, seed), so both configurations refine exactly
the same plans. The plans are those the Baseline tries on each problem (its first round).
Each plan is refined under each, in rotating order, in one process, so machine noise
hits all alike. `reach` and `boxes` never change an outcome (what they skip cannot
collide); `stall` and `hand` may (`hand` skips IK's draws of random seeds, so the later
draws differ), and the count of plans whose outcome or draw count changed is reported,
with each configuration's successes.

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
from services.planner.refinement import collision, kinematics
from services.planner.refinement.collision import CollisionChecker
from services.planner.refinement.refiner import Refiner
from services.planner.scoring import BaselineScorer
from shared.schemas import TaskPlan

SETS = ("table-to-fridge", "fridge-to-fridge")
SHORTCUTS = ("reach", "boxes", "stall", "hand")
# Each configuration by the shortcuts it undoes; the first is the refiner as it is.
CONFIGS = {"with-shortcuts": (), "without-hand": ("hand",), "without": SHORTCUTS}


@contextmanager
def undone(shortcuts: tuple[str, ...]) -> Iterator[None]:
    """The refiner with the named shortcuts undone."""
    saved = (
        kinematics.STALL_DISTANCE,
        CollisionChecker.in_reach,
        collision.boxes_meet,
        CollisionChecker.hand_free,
    )
    if "stall" in shortcuts:
        kinematics.STALL_DISTANCE = math.inf
    if "reach" in shortcuts:
        CollisionChecker.in_reach = lambda self, attachment=None: tuple(
            self.world.body_ids.values()
        )
    if "boxes" in shortcuts:
        collision.boxes_meet = lambda a, b: True
    if "hand" in shortcuts:
        CollisionChecker.hand_free = lambda self, *args: True
    try:
        yield
    finally:
        (
            kinematics.STALL_DISTANCE,
            CollisionChecker.in_reach,
            collision.boxes_meet,
            CollisionChecker.hand_free,
        ) = saved


def tried_plans(problem_set: str, seed: int, max_seconds: float) -> tuple[object, list[TaskPlan]]:
    problem = generate_problem(problem_set, seed)
    solution = plan(problem, BaselineScorer(), PlannerConfig.from_options(max_seconds=max_seconds))
    plans = list(dict.fromkeys(a.plan for a in solution.statistics.attempts))
    return problem, [TaskPlan.parse(p) for p in plans]


def measure(problem, plans: list[TaskPlan], shift: int) -> list[dict]:
    rows = []
    names = list(CONFIGS)
    with Refiner(problem) as refiner:
        for i, task_plan in enumerate(plans):
            row: dict = {"plan": task_plan.skeleton}
            k = (i + shift) % len(names)
            for name in names[k:] + names[:k]:
                with undone(CONFIGS[name]):
                    result = refiner.refine(task_plan)
                row[name] = {
                    "status": str(result.status),
                    "draws": result.attempts,
                    "seconds": round(result.seconds, 4),
                }
            rows.append(row)
    return rows


def summarise(rows: list[dict]) -> dict:
    names = list(CONFIGS)
    total = {name: sum(r[name]["seconds"] for r in rows) for name in names}

    def outcome(row: dict, name: str) -> tuple:
        return row[name]["status"], row[name]["draws"]

    success = [r for r in rows if all(r[name]["status"] == "success" for name in names)]
    return {
        "plans": len(rows),
        "plans_whose_outcome_changed": {
            name: sum(outcome(r, name) != outcome(r, names[0]) for r in rows)
            for name in names[1:]
        },
        "successes": {
            name: sum(r[name]["status"] == "success" for r in rows) for name in names
        },
        "seconds": {name: round(v, 2) for name, v in total.items()},
        "ratio_total": {
            name: round(total[names[0]] / total[name], 3) for name in names[1:]
        },
        "successful_plans": len(success),
        "median_seconds_per_successful_refinement": {
            name: round(statistics.median(r[name]["seconds"] for r in success), 3)
            for name in names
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
            rows += measure(problem, plans, shift=seed)
        result["sets"][problem_set] = summarise(rows)
    emit(result, args.out)


if __name__ == "__main__":
    main()
