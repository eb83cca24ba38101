"""Chaos and load on the local stack (issue 17, part 4): nothing lost, nothing stuck.

Brings the local stack up (Redis with its append-only file, renderer, scorer with the
shipped model, planner API, 2 workers; supervised) and runs, in order:

1. `kills`: 40 small planning jobs (and further batches of 40 while kills remain) while
   a chaos loop SIGKILLs a random worker (its whole process group, as a lost container)
   20 times. Every job must end `finished` or
   `failed` with a reason; none stuck (not ended by the deadline), none lost (404).
   Most jobs ask for retries (`options.retries` 10): every one of those must finish; a
   few ask for none: a killed one fails, saying the worker died.
   A worker is killed only once it has run `min_uptime` (10 s), as a crash in service
   would be: killed sooner, five times in a row, the supervisor gives it up as broken.
2. `redis_restart`: the workers held down, 20 jobs queued, Redis SIGTERMed (the
   supervisor starts it again, on its append-only file); every job must still be
   queued, and once the workers are back, every one runs to its end.
3. `scorer_kill`: `pigi` jobs queued and the scorer SIGKILLed (held down) as the first
   of them runs: every job finishes, those that reached scoring flagged
   `scorer_unavailable`; the scorer started again, later jobs use it (not flagged).
4. `load`: 50 concurrent clients, each submitting a job and polling its status for 60 s
   (a new job when its own ends): 0 errors; latency of GET /v1/jobs/{id} (p50, p99;
   target p99 under 50 ms) and of the submissions. Unfinished jobs are canceled at the end.
   The clients run in 2 processes (`Sizes.client_processes`): one process driving all 50
   spent most of a core on them, and the replies waiting for it counted as latency.
   Beside the clients' latency, the API's own seconds for the same reads (`server_*`,
   from its `pigi_planner_request_seconds` histogram, read before and after): what the
   clients measure over that is the wait for a CPU, the network and their own loops.

    python bench/chaos.py --out bench/results/chaos.json     # 5-20 minutes here
    python bench/chaos.py --quick --out /tmp/chaos.json      # a smoke run: a few minutes
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import platform
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field, fields
from datetime import UTC, datetime
from multiprocessing import get_context
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import httpx
from bench_output import emit

from services.client import PlannerClient, ServiceError
from services.stack.stack import (
    StackConfig,
    StackState,
    alive,
    down,
    start_service,
    state_file,
    stop_service,
    up,
)
from shared.schemas.jobs import JobRequest, JobStatus
from shared.worker_pool import worker_pool

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "fridges.pt"
PROBLEM_SET = "table-to-fridge"
# small problems with small budgets: seconds each, so the bench takes minutes
OPTIONS = {"k": 10, "plan_seconds": 5.0, "plan_attempts": 20, "max_seconds": 30.0}
LATENCY_TARGET_MS = 50.0


@dataclass(frozen=True)
class Sizes:
    jobs: int = 40
    kills: int = 20
    no_retry_jobs: int = 6  # of `jobs`: with `retries` 0
    redis_jobs: int = 20
    scorer_jobs: int = 4
    scorer_later_jobs: int = 2
    clients: int = 50
    client_processes: int = 2  # the load's clients, spread over this many processes
    load_seconds: float = 60.0
    deadline: float = 1800.0  # seconds for a scenario's jobs to end, else they are stuck


QUICK = Sizes(
    jobs=6,
    kills=3,
    no_retry_jobs=1,
    redis_jobs=4,
    scorer_jobs=2,
    scorer_later_jobs=1,
    clients=8,
    load_seconds=8.0,
    deadline=600.0,
)


def current(directory: Path) -> StackState:
    return StackState.read(state_file(directory))


def request(seed: int, planner: str = "baseline", **options) -> JobRequest:
    return JobRequest(
        problem_set=PROBLEM_SET, seed=seed, planner=planner, options={**OPTIONS, **options}
    )


def settle(c: PlannerClient, ids: list[str], deadline: float) -> dict[str, JobStatus | None]:
    """Each job's last status once all ended or the deadline passed (None: 404, lost)."""
    last: dict[str, JobStatus | None] = {}
    pending = list(ids)
    end = time.monotonic() + deadline
    while pending and time.monotonic() < end:
        for job_id in list(pending):
            try:
                status = c.status(job_id)
            except ServiceError as err:
                if err.status_code == 404:
                    last[job_id] = None
                    pending.remove(job_id)
                    continue
                raise
            last[job_id] = status
            if status.state.done:
                pending.remove(job_id)
        time.sleep(1.0)
    return last


def outcome(statuses: dict[str, JobStatus | None]) -> dict:
    """Counts: finished, failed (each with its reason), canceled, lost, stuck."""
    lost = [i for i, s in statuses.items() if s is None]
    stuck = [i for i, s in statuses.items() if s is not None and not s.state.done]
    failed = [s for s in statuses.values() if s is not None and s.state == "failed"]
    return {
        "jobs": len(statuses),
        "finished": sum(1 for s in statuses.values() if s is not None and s.state == "finished"),
        "failed": len(failed),
        "failed_without_reason": sum(1 for s in failed if not s.error),
        "failure_reasons": sorted({s.error.split(":")[0] for s in failed if s.error}),
        "canceled": sum(1 for s in statuses.values() if s is not None and s.state == "canceled"),
        "lost": len(lost),
        "stuck": len(stuck),
        "stuck_states": sorted({statuses[i].state.value for i in stuck}),
        "retried": sum(1 for s in statuses.values() if s is not None and s.attempt > 1),
        "solved": sum(
            1 for s in statuses.values() if s is not None and s.result and s.result.success
        ),
    }


# --- 1. workers killed ------------------------------------------------------------------


def chaos_loop(directory: Path, kills: int, stop: threading.Event, log: list[dict]) -> None:
    """SIGKILL a random worker `kills` times, each once it has run 10 s (min_uptime)."""
    rng = random.Random(17)
    first_seen: dict[int, float] = {}
    t0 = time.monotonic()
    while len(log) < kills and not stop.is_set():
        now = time.monotonic()
        ripe = []
        for p in current(directory).processes:
            if not p.name.startswith("worker") or p.state != "up" or not alive(p):
                continue
            first_seen.setdefault(p.pid, now)
            if now - first_seen[p.pid] >= 11.0:
                ripe.append(p)
        if ripe:
            victim = rng.choice(ripe)
            try:
                os.killpg(victim.pid, signal.SIGKILL)
            except ProcessLookupError:
                continue
            log.append({"at_s": round(now - t0, 1), "worker": victim.name, "pid": victim.pid})
            stop.wait(rng.uniform(2.0, 8.0))
        else:
            stop.wait(0.5)


def kills(state: StackState, sizes: Sizes) -> dict:
    directory = Path(state.dir)
    log: list[dict] = []
    stop = threading.Event()
    with PlannerClient(state.planner_url) as c:
        plain = set(range(sizes.no_retry_jobs))
        ids = [
            c.submit(request(seed, retries=0 if seed in plain else 10)).id
            for seed in range(sizes.jobs)
        ]
        no_retry = {ids[i] for i in plain}
        chaos = threading.Thread(target=chaos_loop, args=(directory, sizes.kills, stop, log))
        start = time.monotonic()
        chaos.start()
        statuses = settle(c, ids, sizes.deadline)
        # A worker is killed only once it has run min_uptime, so on a fast machine the
        # jobs can all end before the kills are made: keep the pool busy with further
        # batches (with retries) until they are.
        seed = sizes.jobs
        while len(log) < sizes.kills and (left := sizes.deadline - (time.monotonic() - start)) > 0:
            more = [c.submit(request(s, retries=10)).id for s in range(seed, seed + sizes.jobs)]
            seed += sizes.jobs
            ids += more
            statuses |= settle(c, more, left)
        stop.set()
        chaos.join()
        wall = time.monotonic() - start
        workers = c.queue().workers
    with_retries = {i: s for i, s in statuses.items() if i not in no_retry}
    without = {i: s for i, s in statuses.items() if i in no_retry}
    restarts = {p.name: p.restarts for p in current(directory).processes}
    return {
        **outcome(statuses),
        "kills": len(log),
        "kills_log": log,
        "with_retries": outcome(with_retries),
        "without_retries": outcome(without),
        "worker_restarts": {n: r for n, r in restarts.items() if n.startswith("worker")},
        "workers_alive_after": workers,
        "wall_seconds": round(wall, 1),
        "met": (
            outcome(statuses)["lost"] == 0
            and outcome(statuses)["stuck"] == 0
            and outcome(statuses)["failed_without_reason"] == 0
            and outcome(with_retries)["finished"] == len(with_retries)
            and len(log) == sizes.kills
        ),
    }


# --- 2. Redis restarted -----------------------------------------------------------------


def wait_answering(c: PlannerClient, timeout: float = 60.0) -> float:
    start = time.monotonic()
    while True:
        try:
            c.queue()
            return time.monotonic() - start
        except ServiceError:
            if time.monotonic() - start > timeout:
                raise
            time.sleep(0.1)


def redis_restart(state: StackState, sizes: Sizes) -> dict:
    directory = Path(state.dir)
    workers = [p.name for p in current(directory).processes if p.name.startswith("worker")]
    for name in workers:
        stop_service(directory, name)
    with PlannerClient(state.planner_url) as c:
        ids = [c.submit(request(100 + seed)).id for seed in range(sizes.redis_jobs)]
        before = c.queue().queued
        redis = current(directory).process("redis")
        os.kill(redis.pid, signal.SIGTERM)
        t0 = time.monotonic()
        while current(directory).process("redis").pid == redis.pid:
            time.sleep(0.05)
        down_s = time.monotonic() - t0 + wait_answering(c)
        after = c.queue().queued
        states = {}
        for job_id in ids:
            try:
                states[job_id] = c.status(job_id).state.value
            except ServiceError:
                states[job_id] = "lost"
        for name in workers:
            start_service(directory, name)
        statuses = settle(c, ids, sizes.deadline)
    still_queued = sum(1 for s in states.values() if s == "queued")
    result = outcome(statuses)
    return {
        "queued_before": before,
        "queued_after_restart": after,
        "jobs_still_queued": still_queued,
        "lost_in_restart": sizes.redis_jobs - still_queued,
        "redis_restarts": current(directory).process("redis").restarts,
        "redis_back_in_s": round(down_s, 2),
        "then_run": result,
        "met": still_queued == sizes.redis_jobs and result["lost"] == 0 and result["stuck"] == 0,
    }


def _epoch(iso: str) -> float:
    when = datetime.fromisoformat(iso)
    return (when if when.tzinfo else when.replace(tzinfo=UTC)).timestamp()


# --- 3. the scorer killed ---------------------------------------------------------------


def scorer_kill(state: StackState, sizes: Sizes) -> dict:
    directory = Path(state.dir)
    with PlannerClient(state.planner_url) as c:
        ids = [c.submit(request(200 + s, planner="pigi")).id for s in range(sizes.scorer_jobs)]
        deadline = time.monotonic() + 300
        while c.status(ids[0]).state != "started" and time.monotonic() < deadline:
            time.sleep(0.1)
        stop_service(directory, "scorer", grace=0.0)  # SIGTERM, SIGKILL; held down
        killed_at = time.time()
        during = settle(c, ids, sizes.deadline)
        start_service(directory, "scorer")
        t0 = time.monotonic()
        while True:
            try:
                if httpx.get(f"{state.scorer_url}/readyz", timeout=5).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        back_s = time.monotonic() - t0
        later_ids = [
            c.submit(request(300 + s, planner="pigi")).id for s in range(sizes.scorer_later_jobs)
        ]
        later = settle(c, later_ids, sizes.deadline)

    def rows(statuses: dict[str, JobStatus | None]) -> list[dict]:
        out = []
        for s in statuses.values():
            result = s.result if s is not None else None
            out.append(
                {
                    "state": s.state.value if s is not None else "lost",
                    "scorer_unavailable": result.scorer_unavailable if result else None,
                    "success": result.success if result else None,
                    "started_after_kill": bool(
                        s is not None and s.started_at and _epoch(s.started_at) >= killed_at
                    ),
                }
            )
        return out

    during_rows, later_rows = rows(during), rows(later)
    return {
        "during": outcome(during),
        "during_flagged_scorer_unavailable": sum(1 for r in during_rows if r["scorer_unavailable"]),
        "during_jobs": during_rows,
        "scorer_back_in_s": round(back_s, 2),
        "later": outcome(later),
        "later_used_scorer": sum(1 for r in later_rows if r["scorer_unavailable"] is False),
        "met": (
            all(r["state"] == "finished" for r in during_rows)
            and all(r["scorer_unavailable"] for r in during_rows if r["started_after_kill"])
            and all(r["state"] == "finished" and not r["scorer_unavailable"] for r in later_rows)
        ),
    }


# --- 4. load ----------------------------------------------------------------------------


def _percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q / 100 * (len(ordered) - 1)))]


async def _client(
    http: httpx.AsyncClient,
    index: int,
    end: float,
    reads: list[float],
    submits: list[float],
    errors: list[str],
    ids: list[str],
) -> None:
    seed = 1000 + index * 100
    while time.monotonic() < end:
        t = time.perf_counter()
        try:
            reply = await http.post("/v1/jobs", json=request(seed).model_dump(mode="json"))
        except httpx.HTTPError as err:
            errors.append(f"submit: {type(err).__name__}")
            continue
        submits.append(time.perf_counter() - t)
        if reply.status_code != 202:
            errors.append(f"submit: HTTP {reply.status_code}")
            await asyncio.sleep(0.5)
            continue
        job_url = reply.json()["url"]
        ids.append(reply.json()["id"])
        seed += 1
        while time.monotonic() < end:
            t = time.perf_counter()
            try:
                reply = await http.get(job_url)
            except httpx.HTTPError as err:
                errors.append(f"status: {type(err).__name__}")
                continue
            reads.append(time.perf_counter() - t)
            if reply.status_code != 200:
                errors.append(f"status: HTTP {reply.status_code}")
            elif reply.json()["state"] in ("finished", "failed", "canceled", "stopped"):
                break
            await asyncio.sleep(0.2)


async def _probe(http: httpx.AsyncClient, end: float, reads: list[float]) -> None:
    """GET /healthz (no Redis, no schema) beside the clients: the control. If it is as
    slow as the status reads, the time goes to waiting for a CPU, not to the read path."""
    while time.monotonic() < end:
        t = time.perf_counter()
        with contextlib.suppress(httpx.HTTPError):
            await http.get("/healthz")
            reads.append(time.perf_counter() - t)
        await asyncio.sleep(0.2)


@dataclass
class _Samples:
    """What one client process measured (seconds), and the jobs its clients submitted."""

    reads: list[float] = field(default_factory=list)
    submits: list[float] = field(default_factory=list)
    probes: list[float] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    ids: list[str] = field(default_factory=list)

    def add(self, other: _Samples) -> None:
        for f in fields(self):
            getattr(self, f.name).extend(getattr(other, f.name))


async def _clients(url: str, first: int, count: int, seconds: float, probe: bool) -> _Samples:
    got = _Samples()
    limits = httpx.Limits(max_connections=count + 1, max_keepalive_connections=count + 1)
    async with httpx.AsyncClient(base_url=url, timeout=30, limits=limits) as http:
        end = time.monotonic() + seconds
        await asyncio.gather(
            *([_probe(http, end, got.probes)] if probe else []),
            *(
                _client(http, i, end, got.reads, got.submits, got.errors, got.ids)
                for i in range(first, first + count)
            ),
        )
    return got


def _client_process(url: str, first: int, count: int, seconds: float, probe: bool) -> _Samples:
    return asyncio.run(_clients(url, first, count, seconds, probe))


async def _cancel(url: str, ids: list[str]) -> None:
    async with httpx.AsyncClient(base_url=url, timeout=30) as http:
        for job_id in ids:  # leave the workers free for what follows
            await http.delete(f"/v1/jobs/{job_id}")


STATUS_ROUTE = ("GET", "/v1/jobs/{job_id}")


def _status_buckets(url: str) -> dict[float, float]:
    """The API's cumulative histogram of status-read seconds: bucket bound -> count."""
    from prometheus_client.parser import text_string_to_metric_families

    text = httpx.get(f"{url}/metrics", timeout=30).text
    out: dict[float, float] = {}
    for family in text_string_to_metric_families(text):
        if family.name != "pigi_planner_request_seconds":
            continue
        for sample in family.samples:
            labels = sample.labels
            if sample.name.endswith("_bucket") and (labels["method"], labels["route"]) == (
                STATUS_ROUTE
            ):
                out[float(labels["le"])] = sample.value
    return out


def _histogram_quantile(q: float, before: dict[float, float], after: dict[float, float]):
    """The q-quantile (0-1) of what was observed between two reads of a cumulative
    histogram, interpolated within its bucket as Prometheus does; None without samples."""
    bounds = sorted(after)
    counts = [after[b] - before.get(b, 0.0) for b in bounds]
    if not counts or counts[-1] <= 0:
        return None
    rank, lower, below = q * counts[-1], 0.0, 0.0
    for bound, count in zip(bounds, counts, strict=True):
        if count >= rank:
            if bound == float("inf"):
                return lower
            return lower + (bound - lower) * (rank - below) / max(count - below, 1e-12)
        lower, below = bound, count
    return lower


def _load(url: str, clients: int, seconds: float, processes: int) -> dict:
    """`clients` polling clients spread over `processes` processes: one Python process
    driving 50 clients spends most of a core on them, and its own queue of replies
    waiting to be read then counts as the server's latency."""
    share = [clients // processes + (i < clients % processes) for i in range(processes)]
    firsts = [sum(share[:i]) for i in range(processes)]
    got = _Samples()
    server_before = _status_buckets(url)
    with worker_pool(processes, mp_context=get_context("spawn")) as pool:
        parts = [
            pool.submit(_client_process, url, first, n, seconds, first == 0)
            for first, n in zip(firsts, share, strict=True)
            if n
        ]
        for part in parts:
            got.add(part.result())
    server_after = _status_buckets(url)
    asyncio.run(_cancel(url, got.ids))
    ms = [r * 1000 for r in got.reads]
    return {
        "clients": clients,
        "client_processes": processes,
        "seconds": seconds,
        "status_reads": len(ms),
        "submissions": len(got.submits),
        "errors": len(got.errors),
        "error_kinds": sorted(set(got.errors))[:10],
        "status_p50_ms": round(_percentile(ms, 50), 2) if ms else None,
        "status_p99_ms": round(_percentile(ms, 99), 2) if ms else None,
        "status_max_ms": round(max(ms), 2) if ms else None,
        "status_mean_ms": round(statistics.mean(ms), 2) if ms else None,
        **{
            f"server_status_p{q}_ms": _ms(_histogram_quantile(q / 100, server_before, server_after))
            for q in (50, 99)
        },
        "healthz_p50_ms": round(_percentile([p * 1000 for p in got.probes], 50), 2),
        "healthz_p99_ms": round(_percentile([p * 1000 for p in got.probes], 99), 2),
        "submit_p50_ms": round(_percentile([s * 1000 for s in got.submits], 50), 2),
        "submit_p99_ms": round(_percentile([s * 1000 for s in got.submits], 99), 2),
    }


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else round(seconds * 1000, 2)


def load(state: StackState, sizes: Sizes) -> dict:
    result = _load(state.planner_url, sizes.clients, sizes.load_seconds, sizes.client_processes)
    result["met"] = result["errors"] == 0 and (result["status_p99_ms"] or 0) < LATENCY_TARGET_MS
    return result


SCENARIOS = {"kills": kills, "redis_restart": redis_restart, "scorer_kill": scorer_kill}


def _commit() -> str | None:
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        )
    except OSError:
        return None
    return head.stdout.strip() or None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="a smoke run: few jobs, seconds")
    parser.add_argument("--scenarios", default="kills,redis_restart,scorer_kill,load")
    parser.add_argument("--out", default="bench/results/chaos.json")
    parser.add_argument(
        "--before",
        help="an earlier result of this bench (say, before a fix): its `load` is kept as "
        "`load_before`, to compare",
    )
    parser.add_argument(
        "--update",
        action="store_true",
        help="keep the other scenarios' results already in --out; replace those run now",
    )
    args = parser.parse_args()
    if not MODEL.exists():
        raise SystemExit(f"no model at {MODEL}: the scorer scenario needs one")
    sizes = QUICK if args.quick else Sizes()
    load_average = os.getloadavg()
    results: dict[str, dict] = {}
    wall = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="pigi-chaos-") as directory:
        config = StackConfig(
            dir=Path(directory),
            workers=2,
            model=str(MODEL),
            redis_url=None,
            ports={"redis": 0, "renderer": 0, "scorer": 0, "planner": 0},
            timeout=180.0,
            env={"OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"},
            api_token=None,
        )
        state = up(config)
        try:
            for name in args.scenarios.split(","):
                start = time.monotonic()
                run = load if name == "load" else SCENARIOS[name]
                results[name] = {
                    **run(state, sizes),
                    "seconds": round(time.monotonic() - start, 1),
                    "commit": _commit(),
                }
                print(name, json.dumps(results[name])[:600], flush=True)
        finally:
            down(Path(directory), grace=5.0)
    out = {
        "bench": "chaos",
        "quick": args.quick,
        "sizes": sizes.__dict__,
        "problem_set": PROBLEM_SET,
        "options": OPTIONS,
        "targets": {
            "kills": "0 lost, 0 stuck, every failed job with a reason, with retries every job finished",
            "redis_restart": "every queued job still queued",
            "scorer_kill": "every pigi job finished, flagged scorer_unavailable once the scorer is gone; later jobs use it again",
            "load": f"0 errors, GET /v1/jobs/{{id}} p99 under {LATENCY_TARGET_MS:g} ms",
        },
        "met": all(r.get("met") for r in results.values()),
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_at_start": [round(x, 2) for x in load_average],
            "python": platform.python_version(),
        },
        "wall_seconds": round(time.monotonic() - wall, 1),
        **results,
    }
    if args.update and Path(args.out).exists():
        earlier = json.loads(Path(args.out).read_text())
        kept = {k: v for k, v in earlier.items() if k in SCENARIOS or k in ("load", "load_before")}
        out = {**out, **{k: v for k, v in kept.items() if k not in results}}
        out["met"] = all(out[k].get("met") for k in (*SCENARIOS, "load") if k in out)
    if args.before:
        before = json.loads(Path(args.before).read_text())
        out["load_before"] = {**before["load"], "commit": before.get("commit")}
    out["commit"] = _commit()
    emit(out, args.out, indent=1)


if __name__ == "__main__":
    main()
