"""The local stack's supervisor: it starts the stack's processes, then keeps them running.

`pigi up` writes `<dir>/stack.json` and starts `python -m services.stack supervise --dir
DIR` detached; the supervisor is the parent of every process of the stack.

1. Start, in order: Redis (waiting until it answers), the renderer, the scorer, the
   planner API, the workers; then wait until each is healthy (the renderer's /healthz,
   the scorer's /readyz, the planner's /healthz, every worker alive at /v1/queue, then
   the planner's /readyz). Status `up`. If one exits, or is not healthy in time, stop
   them all, record status `failed` with the reason and the log's tail, and exit 1.
2. Watch: a process that exits is restarted as its `RestartPolicy` says (a short
   backoff, doubled for each quick exit in a row; after `max_quick_exits` it is left
   down, state `gave-up`, with a note saying so in stack.json and this log). Restarts are
   counted in stack.json and published to Redis for the planner API's /metrics
   (services.planner.process_report). A process held by `pigi stack-stop` stays down
   until `pigi stack-start`.

SIGTERM (what `pigi down` sends first) makes it stop supervising and exit, leaving the
processes as they are: `down` then stops them itself, which works as well when the
supervisor is gone.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
from redis import Redis
from redis.exceptions import RedisError

from services.auth import bearer_headers, token_from_env
from services.planner import process_report
from services.stack import processes
from services.stack.processes import describe_exit, spawn, start_time, tail
from services.stack.redis_server import wait_for_redis
from services.stack.state import Proc, StackState, held_dir, state_file

log = logging.getLogger("pigi.supervisor")


class StackError(RuntimeError):
    """The stack cannot be brought up (or down); the message says which service and why."""


class Stopping(Exception):
    """Told to stop while the stack was starting."""


class Supervisor:
    """Owns the processes of one stack: `start()` them, then `watch()` until `stop` is set."""

    def __init__(
        self,
        directory: Path,
        state: StackState,
        stop: threading.Event | None = None,
        env: dict[str, str] | None = None,
    ) -> None:
        self.directory = Path(directory)
        self.state = state
        self.stop = stop or threading.Event()
        self.env = env  # None: this process's environment
        self.popens: dict[str, subprocess.Popen] = {}
        self.since: dict[str, float] = {}  # monotonic time each process last started
        self.due: dict[str, float] = {}  # when a process waiting in backoff restarts
        self.unpublished = True
        self.next_publish = 0.0
        self.last_error = ""  # what the last health check saw, for the timeout's message
        self._redis: Redis | None = None

    # --- bookkeeping ---------------------------------------------------------------

    def record(self) -> None:
        self.state.write(state_file(self.directory))
        self.unpublished = True

    def held(self, p: Proc) -> bool:
        return (held_dir(self.directory) / p.name).exists()

    def launch(self, p: Proc) -> None:
        self.popens[p.name] = spawn(p, self.env)
        self.since[p.name] = time.monotonic()
        p.state = "up"

    def publish(self, now: float) -> None:
        """Restart counts to Redis for /metrics; retried each second while Redis is away."""
        if not self.unpublished or now < self.next_publish or not self.state.redis_url:
            return
        redis = next((p for p in self.state.processes if p.name == "redis"), None)
        if redis is not None and redis.state != "up":
            return
        if self._redis is None:
            self._redis = Redis.from_url(
                self.state.redis_url, socket_timeout=1.0, socket_connect_timeout=1.0
            )
        reports = [
            process_report.ProcessReport(name=p.name, restarts=p.restarts, state=p.state)
            for p in self.state.processes
        ]
        try:
            process_report.publish(self._redis, reports)
            self.unpublished = False
        except RedisError:
            self.next_publish = now + 1.0

    # --- start ---------------------------------------------------------------------

    def start(self) -> None:
        """Start every process in order and wait until each is healthy (StackError if one
        is not, Stopping if told to stop meanwhile)."""
        s = self.state
        deadline = time.monotonic() + s.timeout
        for p in s.processes:
            self.launch(p)
            self.record()
            if p.ready == "redis":
                self._wait(p, deadline, self._redis_answers, f"Redis at {s.redis_url}")
        for p in s.processes:
            if p.ready and p.ready.startswith("/"):
                self._wait(p, deadline, lambda p=p: self._http_ok(p, p.ready), p.url + p.ready)
        planner = next((p for p in s.processes if p.name == "planner"), None)
        if planner is not None:
            workers = [p for p in s.processes if p.name.startswith("worker")]
            self._wait(
                planner,
                deadline,
                lambda: self._workers_alive(planner) >= len(workers),
                f"{len(workers)} live workers at {planner.url}/v1/queue",
                watch=workers,
            )
            if workers:
                self._wait(planner, deadline, lambda: self._http_ok(planner, "/readyz"), "/readyz")
        s.status = "up"
        self.record()
        log.info("stack up: %s", ", ".join(f"{p.name} (pid {p.pid})" for p in s.processes))

    def _wait(self, proc: Proc, deadline: float, ready, what: str, watch=()) -> None:
        """Until `ready()`; StackError if `proc` (or one of `watch`) exits, or at `deadline`."""
        self.last_error = "no answer"
        while True:
            if self.stop.is_set():
                raise Stopping
            for p in (proc, *watch):
                code = self.popens[p.name].poll()
                if code is not None:
                    raise StackError(
                        f"{p.name} exited while starting ({describe_exit(code)}); "
                        f"{p.log}:\n{tail(p.log)}"
                    )
            if ready():
                return
            if time.monotonic() > deadline:
                raise StackError(
                    f"{proc.name} not healthy in time: {what} ({self.last_error}); see {proc.log}"
                )
            time.sleep(0.2)

    def _redis_answers(self) -> bool:
        try:
            wait_for_redis(self.state.redis_url, timeout=0.5)
            return True
        except TimeoutError as err:
            self.last_error = str(err)
            return False

    def _get(self, p: Proc, path: str) -> httpx.Response | None:
        try:
            return httpx.get(
                f"{p.url}{path}", timeout=2.0, headers=bearer_headers(token_from_env())
            )
        except httpx.HTTPError as err:
            self.last_error = f"{type(err).__name__}: {err}"
            return None

    def _http_ok(self, p: Proc, path: str) -> bool:
        response = self._get(p, path)
        if response is not None and response.status_code != 200:
            self.last_error = f"HTTP {response.status_code}: {response.text[:200]}"
        return response is not None and response.status_code == 200

    def _workers_alive(self, planner: Proc) -> int:
        response = self._get(planner, "/v1/queue")
        try:
            seen = response.json()["workers"] if response is not None else 0
        except (ValueError, KeyError):
            seen = 0
        self.last_error = f"{seen} alive"
        return seen

    # --- watch ---------------------------------------------------------------------

    def watch(self) -> None:
        """Keep every process running until `stop` is set."""
        while not self.stop.is_set():
            self.tick(time.monotonic())
            self.stop.wait(0.2)

    def tick(self, now: float) -> None:
        for p in self.state.processes:
            if p.state == "up":
                code = self.popens[p.name].poll()
                if code is not None:
                    self.exited(p, code, now)
            elif p.state in ("backoff", "gave-up") and self.held(p):
                p.state = "held"
                self.record()
            elif p.state == "backoff" and now >= self.due[p.name]:
                p.restarts += 1
                self.launch(p)
                log.warning("%s restarted (restart %d): pid %d", p.name, p.restarts, p.pid)
                self.record()
            elif p.state == "held" and not self.held(p):
                p.quick_exits, p.note = 0, None
                self.launch(p)
                log.info("%s started on request: pid %d", p.name, p.pid)
                self.record()
        self.publish(now)

    def exited(self, p: Proc, code: int, now: float) -> None:
        p.last_exit = describe_exit(code)
        policy = self.state.policy
        if self.held(p):
            p.state = "held"
            log.info("%s stopped on request (%s)", p.name, p.last_exit)
        else:
            quick = now - self.since[p.name] < policy.min_uptime
            p.quick_exits = p.quick_exits + 1 if quick else 0
            if policy.gives_up(p.quick_exits):
                p.state = "gave-up"
                p.note = (
                    f"exited {p.quick_exits} times in a row within {policy.min_uptime:g} s "
                    f"of starting (last: {p.last_exit}); not restarted; see {p.log}"
                )
                log.error("%s: %s", p.name, p.note)
            else:
                delay = policy.delay(p.quick_exits)
                p.state = "backoff"
                self.due[p.name] = now + delay
                log.warning("%s died (%s); restarting in %.1f s", p.name, p.last_exit, delay)
        self.record()


def supervise(directory: Path) -> int:
    """The supervisor process (`python -m services.stack supervise --dir DIR`)."""
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s", stream=sys.stdout
    )
    logging.getLogger("httpx").setLevel(logging.WARNING)  # not every health poll
    directory = Path(directory)
    state = StackState.read(state_file(directory))
    stop_event = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop_event.set())
    me = os.getpid()
    state.supervisor = Proc(
        name="supervisor",
        cmd=[sys.executable, *sys.argv],
        log=str(directory / "logs" / "supervisor.log"),
        pid=me,
        started=start_time(me) or "?",
        state="up",
    )
    supervisor = Supervisor(directory, state, stop_event)
    supervisor.record()
    try:
        supervisor.start()
    except Stopping:
        state.status = "unsupervised"
        supervisor.record()
        return 0
    except Exception as err:
        message = str(err) if isinstance(err, StackError) else f"{type(err).__name__}: {err}"
        log.error("stack failed to come up: %s", message)
        processes.stop(state.processes, grace=5.0)
        state.status, state.error = "failed", message
        supervisor.record()
        return 1
    supervisor.watch()
    state.status = "unsupervised"
    supervisor.record()
    log.info("supervisor stopping; the processes are left to `pigi down`")
    return 0
