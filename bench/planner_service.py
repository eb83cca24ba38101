"""Planner service throughput: problems solved per minute with 1 and 2 workers.

Brings the local stack up (no renderer, no scorer: baseline jobs), submits the same list
of problems at once, and waits for all; then again with the other worker count. Reports
solved per minute (from the first submission to the last job's end), the ratio 2 / 1
workers, and submission-to-start latency (rq's enqueued_at -> started_at). On a machine
with fewer free cores than workers the ratio is bounded by the cores, not the service:
the output records the CPU count and the load average at the start.

    python bench/planner_service.py --seeds 0:10 --max-seconds 40 --out bench/results/planner_service.json
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_output import emit

from services.client import PlannerClient
from services.stack.stack import StackConfig, down, up
from shared.schemas.jobs import JobRequest, PlanOptions


def run(workers: int, seeds: list[int], problem_set: str, options: PlanOptions) -> dict:
    with tempfile.TemporaryDirectory(prefix="pigi-bench-") as directory:
        config = StackConfig(
            dir=Path(directory),
            workers=workers,
            model=None,
            redis_url=None,
            renderer=False,
            ports={"redis": 0, "planner": 0},
            env={"OMP_NUM_THREADS": "1"},
        )
        state = up(config)
        try:
            with PlannerClient(state.planner_url) as c:
                start = time.time()
                ids = [
                    c.submit(JobRequest(problem_set=problem_set, seed=s, options=options)).id
                    for s in seeds
                ]
                done = [c.wait(i, timeout=1800, poll=0.2) for i in ids]
                end = time.time()
        finally:
            down(Path(directory))
    solved = sum(1 for d in done if d.result and d.result.success)
    latency = [d.queue_seconds for d in done if d.queue_seconds is not None]
    first_start = sorted(latency)[:workers]
    return {
        "workers": workers,
        "problems": len(seeds),
        "solved": solved,
        "wall_seconds": round(end - start, 2),
        "solved_per_minute": round(solved / (end - start) * 60, 3),
        "completed_per_minute": round(len(done) / (end - start) * 60, 3),
        "job_seconds_mean": round(
            statistics.mean(d.result.job_seconds for d in done if d.result), 2
        ),
        # the first `workers` jobs start at once: their latency is the service's overhead
        "start_latency_idle_seconds": round(statistics.mean(first_start), 4),
        "start_latency_mean_seconds": round(statistics.mean(latency), 3),
        "per_worker": {
            w: sum(1 for d in done if d.result and d.result.worker == w)
            for w in sorted({d.result.worker for d in done if d.result})
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--problem-set", default="table-to-fridge")
    parser.add_argument("--seeds", default="0:6", help="'a:b' range or 'a,b,c'")
    # a loose time cap: the attempt budget (work, not seconds) decides outcomes, so a loaded
    # machine changes the time per problem, not which problems are solved
    parser.add_argument("--plan-seconds", type=float, default=10.0)
    parser.add_argument("--plan-attempts", type=int, default=20)
    parser.add_argument("--k", type=int, default=20)
    # a per-job cap keeps one slow problem from being the whole tail of a short list
    parser.add_argument("--max-seconds", type=float, default=None)
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--out", default="bench/results/planner_service.json")
    args = parser.parse_args()
    if ":" in args.seeds:
        a, b = args.seeds.split(":")
        seeds = list(range(int(a), int(b)))
    else:
        seeds = [int(s) for s in args.seeds.split(",")]
    options = PlanOptions(
        k=args.k,
        plan_seconds=args.plan_seconds,
        plan_attempts=args.plan_attempts,
        max_seconds=args.max_seconds,
    )
    load = os.getloadavg()
    runs = [run(int(w), seeds, args.problem_set, options) for w in args.workers.split(",")]
    by = {r["workers"]: r for r in runs}
    out = {
        "bench": "planner_service",
        "problem_set": args.problem_set,
        "seeds": seeds,
        "options": options.model_dump(),
        "planner": "baseline",
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_at_start": [round(x, 2) for x in load],
            "python": platform.python_version(),
        },
        "runs": runs,
    }
    if 1 in by and 2 in by and by[1]["solved_per_minute"]:
        out["ratio_2_over_1"] = round(by[2]["solved_per_minute"] / by[1]["solved_per_minute"], 3)
        out["note"] = (
            f"{os.cpu_count()} CPUs, load {load[0]:.1f} at the start: the ratio is bounded by "
            "free cores, not by the service"
        )
    emit(out, args.out, indent=1)


if __name__ == "__main__":
    main()
