"""The order of the planner's tries after its first pass, compared in one run.

When every candidate failed its first try, the planner tries each again with fresh
refinement samples, once per round (`PlannerConfig.rounds`). Two orders for those tries:
- `rounds`: round by round, each over every plan in the order the first pass first tried
  it (its batches first, what it set aside after), precheck refusals included (the order
  before `batch_sorted.retries`);
- `odds`: `batch_sorted.retries`, the planner's now: the likeliest tries first (the score
  read as odds, each failure cutting them as a feasible plan's failure rate says), the plans
  a precheck refused last.

The problems: generated seeds of a problem set (`--problem-set`, `--seeds`; keep them off
the training and test ranges), or those of a dataset where K* was asked for more than its
first batch (`--dataset`: the record holds more candidates than k). Later rounds are rare:
none in 60 fresh fridge-to-fridge seeds (400-459) at the planner's budget, nor in the 14
training problems with more than k candidates, and 1 in 30 (seed 421) with a third of the
draws (`--plan-attempts 10`, `bench/results/round_order.json`), where both orders took 1-6
plans and 0.7-1.2 s. The one test problem that reaches them, fridge-to-fridge 100032,
is in the README. Each
problem is planned by each planner under `rounds` first; the first pass is the same under
both orders (the draws are the plan's and the seed's), so only a problem that reached a
later round is planned again under `odds`, in the same worker.

    python bench/round_order.py --problem-set fridge-to-fridge --seeds 400:430 \\
        --plan-attempts 10 --planners baseline,pigi --workers 2 --out bench/results/round_order.json
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Callable
from multiprocessing import get_context
from pathlib import Path

from bench_output import emit
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.evaluation.run import scorer_for
from services.planner import batch_sorted
from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset.generate import code_version
from services.planner.dataset.store import read
from services.planner.problems import generate_problem
from shared.schemas import TaskPlan
from shared.schemas.dataset import RecordStatus
from shared.schemas.outcome import PlannerName
from shared.schemas.solution import PlanAttempt

ORDERS = ("rounds", "odds")


def round_by_round(
    attempts: list[PlanAttempt], rounds: int, failures: Callable[[TaskPlan], int] | None = None
) -> list[tuple[float, TaskPlan, int]]:
    """The order before `retries`: round by round, each plan as the first pass first tried it."""
    plans = list({a.plan: (a.score, TaskPlan.parse(a.plan)) for a in attempts}.values())
    return [(s, tp, r) for r in range(1, rounds) for s, tp in plans]


_RETRIES = batch_sorted.retries


def _planned(problem, planner: str, order: str, model: str, max_seconds: float, draws) -> dict:
    batch_sorted.retries = round_by_round if order == "rounds" else _RETRIES
    config = PlannerConfig.from_options(
        planner=planner, max_seconds=max_seconds, plan_attempts=draws
    )
    solution = batch_sorted.plan(problem, scorer_for(planner, problem, model), config)
    stats = solution.statistics
    first_pass = len(dict.fromkeys(a.plan for a in stats.attempts))
    return {
        "seed": problem.seed,
        "planner": planner,
        "order": order,
        "success": stats.success,
        "total_seconds": round(stats.total_seconds, 3),
        "refinement_seconds": round(stats.refinement_seconds, 3),
        "plans_refined": len(stats.attempts),
        "candidates": len(stats.candidates),
        "later_round_refined": max(len(stats.attempts) - first_pass, 0),
        "later_round_seconds": round(sum(a.seconds for a in stats.attempts[first_pass:]), 3),
        "later_round": len(stats.attempts) > first_pass,
    }


def run_one(job: tuple) -> list[dict]:
    """The problem under `rounds`, and under `odds` too when a later round ran."""
    problem, planner, model, max_seconds, draws = job
    rows = [_planned(problem, planner, "rounds", model, max_seconds, draws)]
    if rows[0]["later_round"]:
        rows.append(_planned(problem, planner, "odds", model, max_seconds, draws))
    return rows


def _summary(rows: list[dict]) -> dict:
    """Per planner: how many problems reached a later round, and on those, both orders."""
    out: dict = {}
    for planner in dict.fromkeys(r["planner"] for r in rows):
        mine = [r for r in rows if r["planner"] == planner]
        pairs = {
            r["seed"]: {x["order"]: x for x in mine if x["seed"] == r["seed"]}
            for r in mine
            if r["order"] == "odds"
        }
        per: dict = {
            "problems": len({r["seed"] for r in mine}),
            "solved": sum(r["success"] for r in mine if r["order"] == "rounds"),
            "reached_a_later_round": len(pairs),
        }
        for order in ORDERS:
            if not pairs:
                break
            of = [p[order] for p in pairs.values()]
            per[order] = {
                "total_seconds_mean": round(statistics.mean(r["total_seconds"] for r in of), 3),
                "later_round_refined_mean": round(
                    statistics.mean(r["later_round_refined"] for r in of), 2
                ),
                "later_round_seconds_mean": round(
                    statistics.mean(r["later_round_seconds"] for r in of), 3
                ),
                "solved": sum(r["success"] for r in of),
            }
        if pairs and per["rounds"]["total_seconds_mean"]:
            per["odds_over_rounds_mean"] = round(
                per["odds"]["total_seconds_mean"] / per["rounds"]["total_seconds_mean"], 3
            )
        out[planner] = per
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem-set", default="fridge-to-fridge")
    ap.add_argument("--seeds", default="400:500", help="start:stop of generated problems")
    ap.add_argument("--dataset", default=None, help="instead: a dataset's large problems")
    ap.add_argument("--planners", default="baseline,pigi")
    ap.add_argument("--model", default="models/fridges.pt")
    ap.add_argument("--k", type=int, default=PlannerConfig().k)
    ap.add_argument("--max-seconds", type=float, default=120.0)
    ap.add_argument(
        "--plan-attempts", type=int, default=None, help="draws per plan (fewer: more later rounds)"
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    planners = [PlannerName(p).value for p in args.planners.split(",")]
    if args.dataset:
        problems = [
            r.problem
            for r in read(Path(args.dataset))
            if r.status == RecordStatus.SOLVED and len(r.plans) > args.k
        ]
    else:
        start, stop = (int(x) for x in args.seeds.split(":"))
        problems = [generate_problem(args.problem_set, s) for s in range(start, stop)]
    jobs = [
        (p, planner, args.model, args.max_seconds, args.plan_attempts)
        for p in problems
        for planner in planners
    ]
    rows: list[dict] = []
    with get_context("spawn").Pool(args.workers, maxtasksperchild=8) as pool:
        for out in tqdm(pool.imap_unordered(run_one, jobs), total=len(jobs), desc="round order"):
            rows += out
    rows.sort(key=lambda r: (r["seed"], r["planner"], r["order"]))
    emit(
        {
            "bench": "round_order",
            "code": code_version(),
            "problems": args.dataset or f"{args.problem_set} {args.seeds}",
            "seeds": [p.seed for p in problems],
            "max_seconds": args.max_seconds,
            "plan_attempts": args.plan_attempts,
            "summary": _summary(rows),
            "rows": rows,
        },
        args.out,
    )


if __name__ == "__main__":
    main()
