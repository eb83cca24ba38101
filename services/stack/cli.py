"""Command-line hooks for the planner service and the local stack.

`add_commands(subparsers)` registers `worker`, `up`, `down`, `stack-status`,
`stack-stop`, `stack-start` and `stack-demo` on an argparse subparsers object (the `pigi`
CLI wires it in); each sets `run=handler(args)`. `add_service_commands(subparsers)`
registers the foreground entry points (`planner`, `renderer`, `scorer`, and the stack's
`supervise`) that `python -m services.stack` offers for the stack's processes and
docker-compose.yml. Errors are raised as the CLI's `CliError`
(one line, exit status 2).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from services.cli.arguments import CliError, non_negative, port_or_any
from services.stack.commands import DEFAULT_PORTS

# --- foreground services -------------------------------------------------------------


def _run_planner(args: argparse.Namespace) -> None:
    from services.planner.api import serve
    from services.planner.api.settings import Settings

    overrides = {"redis_url": args.redis_url} if args.redis_url else {}
    if args.scorer_url:
        overrides["scorer_url"] = args.scorer_url
    settings = Settings(**overrides)
    print(f"planner on http://{args.host}:{args.port} (OpenAPI at /docs)", flush=True)
    serve(settings, host=args.host, port=args.port)


def _run_renderer(args: argparse.Namespace) -> None:
    from services.renderer.api import serve
    from services.renderer.settings import Settings

    print(f"renderer on http://{args.host}:{args.port}", flush=True)
    serve(Settings(), host=args.host, port=args.port)


def _run_scorer(args: argparse.Namespace) -> None:
    from services.scorer.api import serve
    from services.scorer.settings import Settings

    overrides: dict = {"model_path": Path(args.model)} if args.model else {}
    if args.renderer_url:
        overrides["renderer_url"] = args.renderer_url
    settings = Settings(**overrides)
    if settings.model_path is None or not Path(settings.model_path).exists():
        raise CliError(f"--model: no checkpoint at {settings.model_path}")
    print(f"scorer on http://{args.host}:{args.port}", flush=True)
    serve(settings, host=args.host, port=args.port)


def _supervise(args: argparse.Namespace) -> None:
    from services.stack.supervisor import supervise

    raise SystemExit(supervise(Path(args.dir)))


def add_service_commands(sub) -> None:
    planner = sub.add_parser("planner", help="run the planner API (jobs on Redis)")
    planner.add_argument("--host", default="127.0.0.1")
    planner.add_argument("--port", type=port_or_any, default=DEFAULT_PORTS["planner"])
    planner.add_argument("--redis-url", help="default: $PIGI_REDIS_URL")
    planner.add_argument("--scorer-url", help="default: $PIGI_PLANNER_SCORER_URL")
    planner.set_defaults(run=_run_planner)

    renderer = sub.add_parser("renderer", help="run the renderer service")
    renderer.add_argument("--host", default="127.0.0.1")
    renderer.add_argument("--port", type=port_or_any, default=DEFAULT_PORTS["renderer"])
    renderer.set_defaults(run=_run_renderer)

    scorer = sub.add_parser("scorer", help="run the scorer service")
    scorer.add_argument("--host", default="127.0.0.1")
    scorer.add_argument("--port", type=port_or_any, default=DEFAULT_PORTS["scorer"])
    scorer.add_argument("--model", help="checkpoint (default: $PIGI_SCORER_MODEL_PATH)")
    scorer.add_argument("--renderer-url")
    scorer.set_defaults(run=_run_scorer)

    supervise = sub.add_parser(
        "supervise", help="the local stack's supervisor (`pigi up` starts it; not by hand)"
    )
    supervise.add_argument("--dir", required=True, help="the stack's directory")
    supervise.set_defaults(run=_supervise)


# --- worker and the local stack ------------------------------------------------------


def _worker(args: argparse.Namespace) -> None:
    from services.planner.api.settings import Settings
    from services.planner.worker import run_worker

    redis_url = args.redis_url or Settings().redis_url
    queues = args.queue or [Settings().queue]
    print(f"worker on {redis_url}, queues {', '.join(queues)}", flush=True)
    run_worker(redis_url, queues, burst=args.burst)


def _config(args: argparse.Namespace):
    from services.stack.stack import StackConfig

    config = StackConfig(
        workers=args.workers, renderer=not args.no_renderer, persist=not args.no_persist
    )
    if args.dir:
        config.dir = Path(args.dir)
    if args.model:
        config.model = args.model
    if args.port is not None:
        config.ports["planner"] = args.port
    for service in ("renderer", "scorer", "redis"):
        port = getattr(args, f"{service}_port")
        if port is not None:
            config.ports[service] = port
    return config


def _describe(state) -> None:
    print(f"planner   {state.planner_url}")
    redis = state.redis_url
    if any(p.name == "redis" for p in state.processes):
        redis += (
            f" ({'persistent: ' + state.dir + '/redis' if state.persist else 'not persistent'})"
        )
    print(f"redis     {redis}")
    print(f"renderer  {state.renderer_url or '-'}")
    if state.scorer_url:
        print(f"scorer    {state.scorer_url} (model {state.model})")
    else:
        print("scorer    - (no model file: pigi jobs fall back to baseline order, flagged)")
    print(f"workers   {state.workers}; logs and pids under {state.dir}")


def _up(args: argparse.Namespace) -> None:
    from services.stack.stack import StackError, up

    try:
        state = up(_config(args))
    except StackError as err:
        raise CliError(str(err)) from None
    _describe(state)
    print(
        f"supervisor pid {state.supervisor.pid} restarts any process that dies "
        "(pigi stack-status: restarts; pigi down: stop all)"
    )


def _down(args: argparse.Namespace) -> None:
    from services.stack.stack import down

    state = down(Path(args.dir) if args.dir else None, grace=args.grace)
    if state is None:
        print("no stack recorded; nothing to stop")
        return
    print(f"stopped {len(state.processes)} processes ({state.dir})")


def _status(args: argparse.Namespace) -> None:
    from services.stack.stack import StackState, alive, state_file

    path = state_file(Path(args.dir) if args.dir else None)
    if not path.exists():
        print("no stack recorded")
        raise SystemExit(1)
    state = StackState.read(path)
    _describe(state)
    sup = state.supervisor
    if sup is not None and alive(sup):
        print(f"supervisor pid {sup.pid}: {state.status}; restarts processes that die")
    else:
        print(f"supervisor DOWN ({state.status}): nothing is restarted")
    if state.error:
        print(f"error     {state.error}")
    for p in state.processes:
        print("  " + _process_line(p, alive(p)))


def _process_line(p, is_alive: bool) -> str:
    shown = {"up": "up" if is_alive else "DOWN", "gave-up": "GAVE UP", "held": "stopped"}
    line = f"{p.name:10s} pid {p.pid or '-':>7}  {shown.get(p.state, p.state):8s}"
    line += f"  restarts {p.restarts}"
    if p.last_exit:
        line += f" (last exit: {p.last_exit})"
    if p.url:
        line += f"  {p.url}"
    if p.note:
        line += f"\n             {p.note}"
    return line


def _stop_service(args: argparse.Namespace) -> None:
    from services.stack.stack import StackError, stop_service

    try:
        proc = stop_service(Path(args.dir) if args.dir else None, args.name, grace=args.grace)
    except StackError as err:
        raise CliError(str(err)) from None
    print(f"stopped {proc.name}; it stays down until `pigi stack-start {proc.name}`")


def _start_service(args: argparse.Namespace) -> None:
    from services.stack.stack import StackError, start_service

    try:
        proc = start_service(Path(args.dir) if args.dir else None, args.name)
    except StackError as err:
        raise CliError(str(err)) from None
    print(f"started {proc.name}: pid {proc.pid}")


def _demo(args: argparse.Namespace) -> None:
    from services.stack.demo import run_demo

    try:
        rows = run_demo(_config(args), seeds=args.seeds, problem_set=args.problem_set)
    except Exception as err:
        if type(err).__name__ in ("StackError", "ServiceError", "TimeoutError"):
            raise CliError(str(err)) from None
        raise
    if args.json:
        print(json.dumps(rows, indent=1))


def _stack_options(p: argparse.ArgumentParser, workers: int = 2) -> None:
    p.add_argument("--workers", type=non_negative, default=workers)
    p.add_argument(
        "--model",
        help="scorer checkpoint (default: $PIGI_SCORER_MODEL or models/fridges.pt); "
        "missing: no scorer",
    )
    p.add_argument("--port", type=port_or_any, help="planner API port (default 8002; 0: any free)")
    for service in ("renderer", "scorer", "redis"):
        p.add_argument(
            f"--{service}-port",
            type=port_or_any,
            help=f"{service} port (default {DEFAULT_PORTS[service]}; 0: any free), so that two "
            "stacks can run on one machine",
        )
    p.add_argument("--dir", help="pids and logs (default: $PIGI_STACK_DIR or build/stack)")
    p.add_argument("--no-renderer", action="store_true", help="the scorer renders in-process")
    p.add_argument(
        "--no-persist",
        action="store_true",
        help="Redis keeps nothing on disk (default: an append-only file under DIR/redis)",
    )


def add_commands(sub) -> None:
    """Register `worker`, `up`, `down`, `stack-status`, `stack-stop`, `stack-start` and
    `stack-demo` on `sub`."""
    worker = sub.add_parser("worker", help="run a planner worker (takes jobs from Redis)")
    worker.add_argument("--redis-url", help="default: $PIGI_REDIS_URL")
    worker.add_argument("--queue", action="append", help="queue name (repeatable)")
    worker.add_argument("--burst", action="store_true", help="exit when the queues are empty")
    worker.set_defaults(run=_worker)

    start = sub.add_parser(
        "up", help="start the local stack (Redis, services, workers) under a supervisor"
    )
    _stack_options(start)
    start.set_defaults(run=_up)

    stop = sub.add_parser("down", help="stop the local stack")
    stop.add_argument("--dir", help="default: $PIGI_STACK_DIR or build/stack")
    stop.add_argument("--grace", type=float, default=10.0, help="seconds before SIGKILL")
    stop.set_defaults(run=_down)

    status = sub.add_parser("stack-status", help="show the local stack's processes")
    status.add_argument("--dir", help="default: $PIGI_STACK_DIR or build/stack")
    status.set_defaults(run=_status)

    for verb, run, what in (
        ("stop", _stop_service, "stop one process and keep it down (no restart)"),
        ("start", _start_service, "let a process stopped by stack-stop run again"),
    ):
        one = sub.add_parser(f"stack-{verb}", help=what)
        one.add_argument("name", help="redis, renderer, scorer, planner, worker-1, ...")
        one.add_argument("--dir", help="default: $PIGI_STACK_DIR or build/stack")
        if verb == "stop":
            one.add_argument("--grace", type=float, default=10.0, help="seconds before SIGKILL")
        one.set_defaults(run=run)

    demo = sub.add_parser(
        "stack-demo", help="bring the stack up, plan a few problems (baseline, pigi), compare"
    )
    _stack_options(demo)
    demo.add_argument("--problem-set", default="table-to-fridge")
    demo.add_argument("--seeds", default="0,1,2", help="comma-separated seeds")
    demo.add_argument("--json", action="store_true", help="also print the rows as JSON")
    demo.set_defaults(run=_demo)
