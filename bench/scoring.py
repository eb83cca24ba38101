"""Scoring cost per problem: today's path (a git ref) against this code, in one run.

For each problem, as the planner meets it: K* finds the first batch (100 plans), then the
scorer scores it, then a later batch (the same plans again stand in for one). Today's path
(`--ref`, run in a worker process on a worktree of that version, under build/reference/)
renders, encodes and scores after K*; this code's planner starts `prepare` in a background
thread as K* starts (`services.planner.scoring.Preparation`) and then scores. Per path:
images, encode and plans seconds, what the planner waits for (the scoring time the
evaluation rows report), and K*'s own seconds (the preparation runs beside it). The two
paths alternate problem by problem, so machine noise hits both alike; both use one torch
thread and start after a warm-up problem. With `--plan`, each problem is also planned in
full by both versions (`stats.scoring_seconds`, as the evaluation rows). Scores of the two
paths are compared. Also kept from before: 100 plans batched against one at a time.

    .venv/bin/python bench/scoring.py --model models/fridges.pt --ref 463bad6 --plan

With `--ref-model`, today's path scores with that model instead: two models on the same
code (`--ref HEAD`) compare their `plans_s` and, with `--plan`, the planner's scoring
seconds (both planners then prepare beside K*).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import torch
from bench_output import emit
from planning_reference import checkout  # bench/ is this script's directory

from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.dataset.generate import code_version
from services.planner.problems import generate_problem
from services.planner.scoring import Preparation
from services.planner.task_planning import plan_topk
from services.scorer.checkpoint import load_model
from services.scorer.inference import Scorer
from services.scorer.train import pick_device

# Table-to-fridge test problems that took 1-3 s in all in the README's evaluation.
SEEDS = (100000, 100002, 100003, 100004, 100005, 100013, 100014, 100016)
K = 100
WARM_UP = 2  # a training seed

# Today's path, in a worker process on the reference tree: only interfaces every version
# has (generate_problem, plan_topk, load_scorer, Scorer.last, plan, PlannerConfig).
_WORKER = """
import json, os, sys, time
os.environ.setdefault("HF_HUB_OFFLINE", "1")
import torch
torch.set_num_threads(1)
from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.problems import generate_problem
from services.planner.task_planning import plan_topk
from services.scorer.inference import load_scorer

scorer = load_scorer(sys.argv[1], device="cpu")
k = int(sys.argv[2])
for line in sys.stdin:
    what, problem_set, seed = line.split()
    problem = generate_problem(problem_set, int(seed))
    if what == "plan":  # a fresh scorer, as a new problem meets it (nothing cached)
        s = plan(problem, load_scorer(sys.argv[1], device="cpu"), PlannerConfig(seed=0))
        s = s.statistics
        row = {"success": s.success, "scoring_s": s.scoring_seconds,
               "task_planning_s": s.task_planning_seconds, "total_s": s.total_seconds}
    else:
        found = plan_topk(problem, k=k)
        t = time.perf_counter()
        scores = scorer.score(problem, found.plans)
        waited = time.perf_counter() - t
        first = dict(vars(scorer.last))
        scorer.score(problem, found.plans)
        row = {"kstar_s": found.seconds, "waited_s": waited, "first": first,
               "again": dict(vars(scorer.last)),
               "scores": dict(zip([p.skeleton for p in found.plans], scores))}
    print(json.dumps(row), flush=True)
"""


class Reference:
    """Today's path: a worker process on the reference tree, one problem per request."""

    def __init__(self, ref: str, model: str) -> None:
        tree = checkout(ref)
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER, str(Path(model).resolve()), str(K)],
            cwd=tree,
            env={**os.environ, "PYTHONPATH": str(tree)},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    def ask(self, what: str, problem_set: str, seed: int) -> dict:
        self.proc.stdin.write(f"{what} {problem_set} {seed}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the reference worker died on {what} {problem_set}:{seed}")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def new_path(scorer: Scorer, problem) -> dict:
    """The planner's first batch as `plan` runs it now, then a later batch."""
    preparation = Preparation(scorer, problem)
    found = plan_topk(problem, k=K)
    t = time.perf_counter()
    preparation.wait()
    scores = scorer.score(problem, found.plans)
    waited = time.perf_counter() - t
    first = dict(vars(scorer.last))
    scorer.score(problem, found.plans)
    return {
        "kstar_s": found.seconds,
        "waited_s": waited,
        "preparation_s": preparation.seconds,
        "first": first,
        "again": dict(vars(scorer.last)),
        "scores": dict(zip([p.skeleton for p in found.plans], scores, strict=True)),
    }


def summary(rows: list[dict]) -> dict:
    def mean(get) -> float:
        return round(statistics.mean(get(r) for r in rows), 4)

    out = {
        "images_s": mean(lambda r: r["first"]["images_s"]),
        "encode_s": mean(lambda r: r["first"]["encode_s"]),
        "plans_s": mean(lambda r: r["first"]["plans_s"]),
        "first_batch_waited_s": mean(lambda r: r["waited_s"]),
        "later_batch_waited_s": mean(lambda r: r["again"]["total_s"]),
        "kstar_s": mean(lambda r: r["kstar_s"]),
    }
    if "preparation_s" in rows[0]:
        out["preparation_beside_kstar_s"] = mean(lambda r: r["preparation_s"])
    return out


def batching(scorer: Scorer, problem, repeats: int) -> dict:
    """100 plans of one problem batched against one at a time, images in hand."""
    plans = plan_topk(problem, k=K).plans
    plans = [plans[i % len(plans)] for i in range(K)]
    prepared = scorer.prepare(problem)

    def timed(fn) -> float:
        fn()  # warm-up
        out = []
        for _ in range(repeats):
            t = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t)
        return statistics.median(out)

    feats, objects = prepared.feats, prepared.objects
    batched = timed(lambda: scorer.score_features(feats, plans, objects))
    one = timed(lambda: [scorer.score_features(feats, [p], objects) for p in plans])
    return {
        "problem": f"{problem.problem_set}:{problem.seed}",
        "objects": len(feats.objects),
        "plans": len(plans),
        "images_s": prepared.images_s,
        "encode_s": prepared.encode_s,
        "batched_median_s": batched,
        "one_at_a_time_median_s": one,
        "speedup": one / batched,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default="models/fridges.pt")
    parser.add_argument("--ref", default="463bad6", help="today's version (a git ref)")
    parser.add_argument(
        "--ref-model",
        help="the model today's path scores with (default: --model); another model makes "
        "this a comparison of models, e.g. a context-once model against the shipped one",
    )
    parser.add_argument("--problem-set", default="table-to-fridge")
    parser.add_argument("--seeds", type=int, nargs="*", default=list(SEEDS))
    parser.add_argument("--plan", action="store_true", help="also plan each problem in full")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="bench/results/scoring.json")
    args = parser.parse_args()
    torch.set_num_threads(1)

    device = pick_device("cpu")
    model, _ = load_model(args.model, device)
    scorer = Scorer(model=model, device=device)
    ref_model = args.ref_model or args.model
    reference = Reference(args.ref, ref_model)
    rows: dict[str, list[dict]] = {"today": [], "new": []}
    plans: dict[str, list[dict]] = {"today": [], "new": []}
    score_diff = 0.0
    try:
        # a first problem, not reported, so neither path's numbers carry torch's warm-up
        reference.ask("score", args.problem_set, WARM_UP)
        new_path(scorer, generate_problem(args.problem_set, WARM_UP))
        for seed in args.seeds:
            problem = generate_problem(args.problem_set, seed)
            today = reference.ask("score", args.problem_set, seed)
            new = new_path(scorer, problem)
            common = today["scores"].keys() & new["scores"].keys()
            score_diff = max(
                [score_diff, *(abs(today["scores"][p] - new["scores"][p]) for p in common)]
            )
            for path, row in (("today", today), ("new", new)):
                row.pop("scores")
                rows[path].append({"seed": seed, **row})
            if args.plan:
                plans["today"].append(reference.ask("plan", args.problem_set, seed))
                s = plan(problem, Scorer(model=model, device=device), PlannerConfig(seed=0))
                s = s.statistics
                plans["new"].append(
                    {
                        "success": s.success,
                        "scoring_s": s.scoring_seconds,
                        "task_planning_s": s.task_planning_seconds,
                        "total_s": s.total_seconds,
                    }
                )
    finally:
        reference.close()
    result = {
        "bench": "scoring",
        "code": code_version(),  # the version measured as "new"
        "device": str(device),
        "cpu": platform.processor() or platform.machine(),
        "torch_threads": torch.get_num_threads(),
        "model": args.model,
        "ref": args.ref,
        "ref_model": ref_model,
        "problems": [f"{args.problem_set}:{s}" for s in args.seeds],
        "plans_per_batch": K,
        "per_problem_mean": {path: summary(r) for path, r in rows.items()},
        "notes": "new: images_s and encode_s run in the background beside K*; the "
        "planner pays first_batch_waited_s (its scoring_seconds: what K* did not hide, "
        "then the plans) and later_batch_waited_s (the plans alone)",
        # the same model on both paths must score alike; two models need not
        "max_score_difference": score_diff if ref_model == args.model else None,
        "rows": rows,
    }
    if args.plan:
        result["planned_mean"] = {
            path: {
                key: round(statistics.mean(r[key] for r in rs), 4)
                for key in ("scoring_s", "task_planning_s", "total_s")
            }
            | {"solved": sum(r["success"] for r in rs)}
            for path, rs in plans.items()
        }
        result["planned"] = plans
    problem = generate_problem(args.problem_set, WARM_UP)
    result["batching"] = batching(scorer, problem, args.repeats)
    result["targets"] = {
        "scoring per problem (first batch waited)": "< 0.15 s mean",
        "batched 100 plans": "< 0.1 s on CPU after images are in hand",
    }
    emit(result, args.out)


if __name__ == "__main__":
    main()
