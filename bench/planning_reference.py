"""The Baseline of another version of the code on the planning bench's problems, for a
same-run comparison with `bench/planning_baseline.py` (run both at once, one worker each,
so machine noise hits both alike).

The version is a git ref, checked out as a worktree under build/reference/<ref>; its
planner runs in a subprocess with that checkout first on the path. Only interfaces that
every version has are used: `generate_problem`, `plan`, `BaselineScorer`,
`PlannerConfig(max_seconds=...)` and `verdict`. Rows go to a JSON-lines file as they
finish (a rerun resumes); the summary has the bench's fields.

    python bench/planning_reference.py --ref f88b262 --seeds 50 --out bench/results/planning_reference.json

`--pair` runs this working tree too, on each problem at the same moment as the reference
(two subprocesses, a core each), so both meet the same machine load problem by problem,
and adds the paired comparison: over the seeds both solve, the median ratio of the
successful refinement's seconds (this tree over the reference) with a bootstrap 95%
interval.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from bench_output import emit
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
SETS = ("table-to-fridge", "fridge-to-fridge")
MAX_SECONDS = 120.0
HERE = "working-tree"  # the label of this checkout's rows under --pair

_RUN = """
import json, sys
from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.problems import generate_problem
from services.planner.scoring import BaselineScorer
from services.planner.validator import verdict

problem = generate_problem(sys.argv[1], int(sys.argv[2]))
solution = plan(problem, BaselineScorer(), PlannerConfig(max_seconds=float(sys.argv[3])))
s = solution.statistics
ok = [a for a in s.attempts if getattr(a, "outcome", getattr(a, "status", "")) == "success"]
print(json.dumps({
    "success": s.success,
    "valid": verdict(solution),
    "total_seconds": s.total_seconds,
    "plans_refined": len(s.attempts),
    "infeasible_refined": s.infeasible_refined if s.success else None,
    "success_refinement_seconds": ok[0].seconds if ok else None,
    "success_plan": ok[0].plan if ok else None,
}))
"""


def checkout(ref: str) -> Path:
    path = ROOT / "build" / "reference" / ref
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), ref],
            check=True,
            capture_output=True,
        )
    return path


def run_one(tree: Path, problem_set: str, seed: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run(
        [sys.executable, "-c", _RUN, problem_set, str(seed), str(MAX_SECONDS)],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def summarise(rows: list[dict]) -> dict:
    solved = [r for r in rows if r["success"]]
    return {
        "problems": len(rows),
        "success_rate": round(len(solved) / len(rows), 3) if rows else None,
        "valid_solutions": sum(r["valid"] is True for r in solved),
        "median_seconds_per_successful_refinement": round(
            statistics.median(r["success_refinement_seconds"] for r in solved), 3
        )
        if solved
        else None,
        "median_total_seconds": round(statistics.median(r["total_seconds"] for r in rows), 2)
        if rows
        else None,
        "unsolved": [r["seed"] for r in rows if not r["success"]],
        "invalid": [r["seed"] for r in solved if r["valid"] is not True],
    }


def paired(ours: list[dict], theirs: list[dict], draws: int = 2000) -> dict:
    """This tree against the reference on the seeds both solved: the median of the per-seed
    ratios of the successful refinement's seconds, and a bootstrap 95% interval of it; and
    the same plan's refinement in both, on the seeds where both solved with one plan."""
    by_seed = {r["seed"]: r for r in theirs if r["success"]}
    same = [
        (r["success_refinement_seconds"], by_seed[r["seed"]]["success_refinement_seconds"])
        for r in ours
        if r["seed"] in by_seed
        and r.get("success_plan")
        and r["success_plan"] == by_seed[r["seed"]].get("success_plan")
    ]
    ratios = [
        r["success_refinement_seconds"] / by_seed[r["seed"]]["success_refinement_seconds"]
        for r in ours
        if r["success"] and r["seed"] in by_seed
    ]
    if not ratios:
        return {"seeds_both_solved": 0}
    rng = np.random.default_rng(0)
    medians = np.median(rng.choice(ratios, size=(draws, len(ratios))), axis=1)
    result = {
        "seeds_both_solved": len(ratios),
        "median_ratio_per_successful_refinement": round(float(np.median(ratios)), 3),
        "ratio_95_interval": [round(float(q), 3) for q in np.quantile(medians, [0.025, 0.975])],
        "seeds_solved_with_the_same_plan": len(same),
    }
    if same:
        ours_s, theirs_s = zip(*same, strict=True)
        result["same_plan_median_seconds"] = {
            "working_tree": round(statistics.median(ours_s), 3),
            "reference": round(statistics.median(theirs_s), 3),
        }
        result["same_plan_ratio_of_medians"] = round(
            statistics.median(ours_s) / statistics.median(theirs_s), 3
        )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref", required=True, help="git ref of the version to run")
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--sets", default=",".join(SETS))
    parser.add_argument("--out", type=Path, default=Path("bench/results/planning_reference.json"))
    parser.add_argument(
        "--pair", action="store_true", help="run this working tree beside it, problem by problem"
    )
    args = parser.parse_args()
    sets = [s for s in args.sets.split(",") if s]
    if any(s not in SETS for s in sets):
        parser.error(f"--sets: known sets are {', '.join(SETS)}")
    trees = {args.ref: checkout(args.ref)} | ({HERE: ROOT} if args.pair else {})
    rows_path = args.out.with_suffix(".rows.jsonl")
    done = {}
    if rows_path.exists():
        for line in rows_path.read_text().splitlines():
            row = json.loads(line)
            done[(row["problem_set"], row["seed"], row["ref"])] = row
    todo = [(ps, s) for s in range(args.seeds) for ps in sets]
    todo = [(ps, s) for ps, s in todo if any((ps, s, ref) not in done for ref in trees)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with rows_path.open("a") as sink, ThreadPoolExecutor(len(trees)) as pool:
        for ps, seed in tqdm(todo, desc=f"problems ({', '.join(trees)})"):
            runs = {
                ref: pool.submit(run_one, tree, ps, seed)
                for ref, tree in trees.items()
                if (ps, seed, ref) not in done
            }
            for ref, run in runs.items():
                row = {"problem_set": ps, "seed": seed, "ref": ref, **run.result()}
                sink.write(json.dumps(row) + "\n")
                sink.flush()
                done[(ps, seed, ref)] = row

    def rows(ps: str, ref: str) -> list[dict]:
        return [
            r for (p, s, f), r in sorted(done.items()) if (p, f) == (ps, ref) and s < args.seeds
        ]

    results = {
        "ref": args.ref,
        "seeds": args.seeds,
        "max_seconds_per_problem": MAX_SECONDS,
        "sets": {ps: summarise(rows(ps, args.ref)) for ps in sets},
    }
    if args.pair:
        from services.planner.dataset.generate import code_version

        results["working_tree"] = {
            "code": code_version(),
            "sets": {ps: summarise(rows(ps, HERE)) for ps in sets},
            "paired": {ps: paired(rows(ps, HERE), rows(ps, args.ref)) for ps in sets},
        }
    emit(results, args.out)


if __name__ == "__main__":
    main()
