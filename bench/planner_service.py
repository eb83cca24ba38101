"""Planner service throughput: problems solved per minute, configurations compared in one run.

Brings the local stack up, submits the same list of problems at once, and waits for all;
then again with the next configuration. Baseline jobs (the default) need neither scorer
nor renderer and compare worker counts (`--workers 1,2`). PIGI jobs (`--planner pigi
--model PATH`) bring the scorer and the renderer up too and compare the scorer's torch
threads at each worker count (`--scorer-threads 2,stack`: `PIGI_SCORER_THREADS`, here
torch's own pool of one thread per core on a 2-core machine, against the stack's choice,
the cores the workers leave, one at least). Reports solved per minute (from the first
submission to the last job's end), the ratios between configurations, and
submission-to-start latency (rq's enqueued_at -> started_at). On a machine with fewer
free cores than workers the ratio is bounded by the cores, not the service: the output
records the CPU count and the load average at the start.

    python bench/planner_service.py --seeds 0:10 --max-seconds 40 --out bench/results/planner_service.json
    python bench/planner_service.py --planner pigi --model models/fridges.pt --workers 2 \
        --scorer-threads 2,stack --problem-set fridge-to-fridge --seeds 0:32 --max-seconds 60 \
        --out bench/results/planner_service_pigi.json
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
from services.planner.dataset.generate import code_version
from services.stack.stack import SCORER_THREADS_ENV, StackConfig, down, up
from services.stack.stack import scorer_threads as stack_scorer_threads
from shared.schemas.jobs import JobRequest, PlanOptions
from shared.schemas.outcome import PlannerName

STACK_THREADS = "stack"  # --scorer-threads: PIGI_SCORER_THREADS unset, the stack's choice


def run(
    workers: int,
    seeds: list[int],
    problem_set: str,
    options: PlanOptions,
    planner: PlannerName = PlannerName.BASELINE,
    model: str | None = None,
    scorer_threads: str = STACK_THREADS,
) -> dict:
    env = {"OMP_NUM_THREADS": "1"}
    if scorer_threads != STACK_THREADS:
        env[SCORER_THREADS_ENV] = scorer_threads
    with tempfile.TemporaryDirectory(prefix="pigi-bench-") as directory:
        config = StackConfig(
            dir=Path(directory),
            workers=workers,
            model=model,
            redis_url=None,
            renderer=model is not None,
            ports={"redis": 0, "planner": 0, "scorer": 0, "renderer": 0},
            env=env,
        )
        state = up(config)
        try:
            with PlannerClient(state.planner_url) as c:
                start = time.time()
                ids = [
                    c.submit(
                        JobRequest(
                            problem_set=problem_set, seed=s, planner=planner, options=options
                        )
                    ).id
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
        "scorer_threads": scorer_threads if model else None,
        # what the scorer ran with: the stack's choice resolved, as the stack resolves it
        # (this run's setting, else the environment's, else the cores the workers leave)
        "scorer_torch_threads": (
            int({**os.environ, **env}.get(SCORER_THREADS_ENV) or stack_scorer_threads(workers))
            if model
            else None
        ),
        "problems": len(seeds),
        "solved": solved,
        "wall_seconds": round(end - start, 2),
        "solved_per_minute": round(solved / (end - start) * 60, 3),
        "completed_per_minute": round(len(done) / (end - start) * 60, 3),
        "job_seconds_mean": round(
            statistics.mean(d.result.job_seconds for d in done if d.result), 2
        ),
        "scoring_seconds_mean": round(
            statistics.mean(d.result.solution.statistics.scoring_seconds for d in done if d.result),
            3,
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
    parser.add_argument("--workers", default="1,2", help="worker counts to compare")
    parser.add_argument(
        "--planner", type=PlannerName, default=PlannerName.BASELINE, choices=list(PlannerName)
    )
    parser.add_argument("--model", help="the scorer's checkpoint (the pigi planner's jobs)")
    parser.add_argument(
        "--scorer-threads",
        default=STACK_THREADS,
        help=f"PIGI_SCORER_THREADS values to compare, e.g. '2,{STACK_THREADS}'",
    )
    parser.add_argument("--out", default="bench/results/planner_service.json")
    args = parser.parse_args()
    if args.planner == PlannerName.ORACLE:
        parser.error("--planner: oracle jobs need labels; choose baseline, baseline-paper or pigi")
    if (args.planner == PlannerName.PIGI) != (args.model is not None):
        parser.error("--model: give a checkpoint with, and only with, --planner pigi")
    if args.model and not Path(args.model).exists():
        parser.error(f"--model: no checkpoint at {args.model}")
    threads = args.scorer_threads.split(",")
    if not args.model and threads != [STACK_THREADS]:
        parser.error("--scorer-threads: only with --planner pigi and --model (a scorer to size)")
    if any(t != STACK_THREADS and not (t.isdigit() and int(t) > 0) for t in threads):
        parser.error(
            f"--scorer-threads: '{STACK_THREADS}' or positive integers, got {args.scorer_threads}"
        )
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
    runs = [
        run(int(w), seeds, args.problem_set, options, args.planner, args.model, t)
        for w in args.workers.split(",")
        for t in threads
    ]
    out = {
        "bench": "planner_service",
        "code": code_version(),
        "problem_set": args.problem_set,
        "seeds": seeds,
        "options": options.model_dump(),
        "planner": str(args.planner),
        "model": args.model,
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_at_start": [round(x, 2) for x in load],
            "python": platform.python_version(),
        },
        "runs": runs,
    }
    by = {(r["workers"], r["scorer_threads"]): r for r in runs}
    first = threads[0] if args.model else None
    one, two = by.get((1, first)), by.get((2, first))
    if one and two and one["solved_per_minute"]:
        out["ratio_2_over_1"] = round(two["solved_per_minute"] / one["solved_per_minute"], 3)
        out["note"] = (
            f"{os.cpu_count()} CPUs, load {load[0]:.1f} at the start: the ratio is bounded by "
            "free cores, not by the service"
        )
    for w in sorted({r["workers"] for r in runs}):
        base = by.get((w, first))
        for t in threads[1:]:
            other = by.get((w, t))
            if base and other and base["solved_per_minute"]:
                key = f"threads_{t}_over_{first}_at_{w}_workers"
                out[key] = round(other["solved_per_minute"] / base["solved_per_minute"], 3)
    emit(out, args.out, indent=1)


if __name__ == "__main__":
    main()
