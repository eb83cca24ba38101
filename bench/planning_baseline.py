"""Baseline planner over seeds per Fridges set: success, refinement cost, wasted plans.

Configurations in one run, interleaved per problem so machine noise hits them alike: the
default per-plan refinement budget and double it (the default pair), and, asked for with
`--configs`, `paper-baseline` (the paper's planner: how many infeasible plans the problems
themselves put before the solution). Results per problem are appended to a JSON-lines
file as they finish, so a rerun resumes where it stopped.

    python bench/planning_baseline.py --seeds 20 --workers 2 --out bench/results/planning_baseline.json

With `--workers 2` on a 2-core machine each problem has a core to itself; budgets count
work (samples, validity checks), so outcomes do not depend on load, only the seconds do.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
from collections import Counter
from concurrent.futures import as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.problems import PROBLEM_SETS, REFINABLE_SETS, generate_problem
from services.planner.scoring import BaselineScorer
from services.planner.validator import verdict
from shared.schemas.outcome import AttemptStatus, PlannerName, Sampler
from shared.schemas.solution import PlanAttempt
from shared.worker_pool import worker_pool

MAX_SECONDS = 120.0
DEFAULT = PlannerConfig.from_options(max_seconds=MAX_SECONDS)
CONFIGS = {
    "default-budget": DEFAULT,
    "double-budget": replace(
        DEFAULT, budget=replace(DEFAULT.budget, attempts=60, motion_checks=4000)
    ),
    # The paper's baseline (length order, sampling only: no prechecks, nothing set aside),
    # for how hard the problems are before our planner's checks: the infeasible plans it
    # refines before the solution are those the problems make fail.
    "paper-baseline": PlannerConfig.from_options(
        planner=PlannerName.BASELINE_PAPER, max_seconds=MAX_SECONDS
    ),
}


def _sampler(attempt: PlanAttempt) -> str:
    """The sampler that ran out on a failed attempt (a precheck's: `opening` for doors over a
    front, `cover` for an open-top space covered over)."""
    if attempt.status == AttemptStatus.PRECHECK and attempt.sampler is None:
        return str(Sampler.OPENING)  # rows from before prechecks named their check
    return str(attempt.sampler) if attempt.sampler is not None else "unknown"


def run_one(problem_set: str, seed: int, config: PlannerConfig) -> dict:
    problem = generate_problem(problem_set, seed)
    solution = plan(problem, BaselineScorer(), config)
    s = solution.statistics
    valid = verdict(solution)
    success_seconds = [a.seconds for a in s.attempts if a.success]
    return {
        "success": s.success,
        "valid": valid,
        "total_seconds": s.total_seconds,
        "task_planning_seconds": s.task_planning_seconds,
        "refinement_seconds": s.refinement_seconds,
        "plans_refined": len(s.attempts),
        "infeasible_refined": s.infeasible_refined if s.success else None,
        # of them, those that reached sampling (a precheck refuses the others in milliseconds)
        "infeasible_sampled": s.infeasible_refined - s.prechecked if s.success else None,
        "success_refinement_seconds": success_seconds[0] if success_seconds else None,
        # refined plans the planner's own validation refused (each then counted a failure)
        "invalid_refinements": sum(a.status == AttemptStatus.INVALID for a in s.attempts),
        "samplers_out": dict(Counter(_sampler(a) for a in s.attempts if not a.success)),
    }


def summarise(rows: list[dict]) -> dict:
    if not rows:
        return {"problems": 0}
    solved = [r for r in rows if r["success"]]
    wasted = [r["infeasible_refined"] for r in solved]
    return {
        "problems": len(rows),
        "success_rate": round(len(solved) / len(rows), 3),
        "valid_solutions": sum(r["valid"] is True for r in solved),
        "invalid_refinements_refused": sum(r.get("invalid_refinements", 0) for r in rows),
        "mean_total_seconds": round(statistics.mean(r["total_seconds"] for r in rows), 2),
        "median_total_seconds": round(statistics.median(r["total_seconds"] for r in rows), 2),
        "median_seconds_per_successful_refinement": round(
            statistics.median(r["success_refinement_seconds"] for r in solved), 3
        )
        if solved
        else None,
        "median_infeasible_before_success": statistics.median(wasted) if wasted else None,
        "infeasible_before_success_histogram": dict(sorted(Counter(wasted).items())),
        "fraction_with_2_or_more_infeasible": round(sum(w >= 2 for w in wasted) / len(solved), 3)
        if solved
        else None,
        "fraction_with_2_or_more_sampled_infeasible": round(
            sum((r.get("infeasible_sampled") or 0) >= 2 for r in solved) / len(solved), 3
        )
        if solved and all("infeasible_sampled" in r for r in solved)
        else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("bench/results/planning_baseline.json"))
    parser.add_argument("--sets", default=",".join(REFINABLE_SETS), help="comma-separated")
    parser.add_argument(
        "--workers", type=int, default=1, help="problems run at once, each in its own process"
    )
    parser.add_argument(
        "--configs",
        default="default-budget,double-budget",
        help=f"comma-separated, of {', '.join(CONFIGS)} (default: %(default)s)",
    )
    parser.add_argument(
        "--summarise-only", action="store_true", help="write the JSON from the rows so far"
    )
    args = parser.parse_args()
    rows_path = args.out.with_suffix(".rows.jsonl")
    done: dict[tuple, dict] = {}
    if rows_path.exists():
        for line in rows_path.read_text().splitlines():
            row = json.loads(line)
            done[(row["problem_set"], row["seed"], row["config"])] = row
    sets = [s for s in args.sets.split(",") if s]
    unknown = [s for s in sets if s not in PROBLEM_SETS]
    if unknown:
        parser.error(
            f"--sets: unknown problem set {unknown[0]!r}; known: {', '.join(PROBLEM_SETS)}"
        )
    configs = [c for c in args.configs.split(",") if c]
    if any(c not in CONFIGS for c in configs):
        parser.error(f"--configs: known configurations are {', '.join(CONFIGS)}")
    jobs = [(ps, seed, name) for ps in sets for seed in range(args.seeds) for name in configs]
    todo = [] if args.summarise_only else [j for j in jobs if j not in done]
    with (
        rows_path.open("a") as sink,
        worker_pool(args.workers, mp_context=get_context("spawn")) as pool,
    ):
        futures = {
            pool.submit(run_one, ps, seed, CONFIGS[name]): (ps, seed, name)
            for ps, seed, name in todo
        }
        for future in tqdm(as_completed(futures), total=len(futures), desc="problems"):
            ps, seed, name = futures[future]
            row = {"problem_set": ps, "seed": seed, "config": name, **future.result()}
            sink.write(json.dumps(row) + "\n")
            sink.flush()
            done[(ps, seed, name)] = row
    from services.planner.dataset.generate import code_version

    summarised = list(dict.fromkeys([*REFINABLE_SETS, *sets]))  # rows kept from other runs too

    results = {
        "machine": platform.platform(),
        "code": code_version(),
        "seeds": args.seeds,
        "complete": all(
            (ps, seed, name) in done
            for ps in summarised
            for seed in range(args.seeds)
            for name in configs
        ),
        "workers": args.workers,
        "max_seconds_per_problem": MAX_SECONDS,
        "sets": {},
    }
    for ps in summarised:
        results["sets"][ps] = {
            name: summarise(
                [r for (p, s, n), r in done.items() if p == ps and n == name and s < args.seeds]
            )
            for name in configs
        }
    text = json.dumps(results, indent=2)
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
