"""`pigi stack-demo`: the stack end to end in one command.

Brings the local stack up (unless one is already up: then uses it and leaves it up),
submits each seed once with `baseline` and once with `pigi`, waits for all, prints a
comparison table (plans refined, time, solved, whether the scorer was reached) and takes
the stack down again.
"""

from __future__ import annotations

from services.client import PlannerClient
from services.stack.stack import StackConfig, down, running, up
from shared.schemas.jobs import JobRequest, PlanOptions

DEMO_OPTIONS = PlanOptions(k=50, plan_seconds=5.0, plan_attempts=40, max_seconds=120.0)


def run_demo(
    config: StackConfig,
    seeds: str = "0,1,2",
    problem_set: str = "table-to-fridge",
    options: PlanOptions = DEMO_OPTIONS,
    timeout: float = 900.0,
) -> list[dict]:
    state = running(config.dir)
    ours = state is None
    if ours:
        print("bringing the stack up ...", flush=True)
        state = up(config)
    try:
        print(
            f"planner {state.planner_url}, {state.workers} workers, scorer "
            f"{state.scorer_url or 'none (pigi falls back to baseline order)'}",
            flush=True,
        )
        rows = []
        with PlannerClient(state.planner_url) as client:
            jobs = []
            for seed in [int(s) for s in seeds.split(",") if s.strip()]:
                for planner in ("baseline", "pigi"):
                    request = JobRequest(
                        problem_set=problem_set, seed=seed, planner=planner, options=options
                    )
                    jobs.append((seed, planner, client.submit(request).id))
            print(f"submitted {len(jobs)} jobs; waiting ...", flush=True)
            for seed, planner, job_id in jobs:
                status = client.wait(job_id, timeout=timeout)
                r = status.result
                rows.append(
                    {
                        "seed": seed,
                        "planner": planner,
                        "state": status.state.value,
                        "solved": bool(r and r.success),
                        "refined": r.attempts if r else None,
                        "seconds": round(r.total_seconds, 2) if r else None,
                        "queue_seconds": status.queue_seconds,
                        "scorer_unavailable": bool(r and r.scorer_unavailable),
                        "error": status.error,
                    }
                )
        _table(rows)
        return rows
    finally:
        if ours:
            down(config.dir)
            print("stack down", flush=True)


def _table(rows: list[dict]) -> None:
    print(f"{'seed':>4}  {'planner':8}  {'solved':6}  {'refined':>7}  {'seconds':>8}  note")
    for r in rows:
        note = r["error"] or (
            "scorer unavailable: baseline order" if r["scorer_unavailable"] else ""
        )
        refined = "-" if r["refined"] is None else str(r["refined"])
        seconds = "-" if r["seconds"] is None else f"{r['seconds']:.2f}"
        print(
            f"{r['seed']:>4}  {r['planner']:8}  {'yes' if r['solved'] else 'no':6}  "
            f"{refined:>7}  {seconds:>8}  {note}"
        )
