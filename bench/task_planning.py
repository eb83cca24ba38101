"""Task-planning speed: median seconds for K* to give k plans, over seeds per problem set.

Compares two configurations in one run (k=100, the default, against k=10) so the ratio
holds on a noisy machine. Target (issue 2): median under 1 s for 100 plans.

    python bench/task_planning.py --seeds 20 --out bench/results/task_planning.json
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.planner.problems import PROBLEM_SETS, REFINABLE_SETS, generate_problem
from services.planner.task_planning import plan_topk

CONFIGS = (100, 10)
TARGET_SECONDS = 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--sets", default=",".join(REFINABLE_SETS), help="comma-separated")
    args = parser.parse_args()
    sets = [s for s in args.sets.split(",") if s]
    if any(s not in PROBLEM_SETS for s in sets):
        parser.error(f"--sets: known problem sets are {', '.join(PROBLEM_SETS)}")

    results: dict = {"machine": platform.platform(), "seeds": args.seeds, "sets": {}}
    for problem_set in sets:
        problems = [generate_problem(problem_set, s) for s in range(args.seeds)]
        row: dict = {}
        for k in CONFIGS:
            times, counts = [], []
            for problem in tqdm(problems, desc=f"{problem_set} k={k}", leave=False):
                result = plan_topk(problem, k=k)
                times.append(result.seconds)
                counts.append(len(result.plans))
            row[f"k={k}"] = {
                "median_seconds": round(statistics.median(times), 4),
                "max_seconds": round(max(times), 4),
                "median_plans": statistics.median(counts),
                "min_plans": min(counts),
            }
        row["ratio_k100_over_k10"] = round(
            row["k=100"]["median_seconds"] / row["k=10"]["median_seconds"], 3
        )
        row["target_met"] = row["k=100"]["median_seconds"] < TARGET_SECONDS
        results["sets"][problem_set] = row
    text = json.dumps(results, indent=2)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
