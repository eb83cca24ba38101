"""`pigi`: problems, task plans, planning, validation, datasets, training, services."""

from __future__ import annotations

import argparse
import json
import os
import sys

from services.cli.arguments import CliError, non_negative, port, positive, positive_float
from shared.schemas import Problem
from shared.schemas.io import SchemaError, dump, load
from shared.schemas.outcome import PlannerName


def _generate_problem(args: argparse.Namespace) -> None:
    from services.planner.problems import SamplingFailed, UnknownProblemSet, generate_problem

    try:
        problem = generate_problem(args.problem_set, args.seed)
    except (UnknownProblemSet, ValueError, SamplingFailed) as err:
        raise CliError(str(err)) from None
    dump(problem, args.out)
    scene = problem.scene
    print(
        f"{problem.problem_set} seed {problem.seed}: {len(scene.bodies)} bodies, "
        f"{len(scene.door_names())} doors, goal {' '.join(map(str, problem.goal))} -> {args.out}"
    )


def _task_plans(args: argparse.Namespace) -> None:
    from services.planner.task_planning import TaskPlanningError, plan_topk

    problem = load(Problem, args.problem)
    try:
        result = plan_topk(problem, k=args.k)
    except (TaskPlanningError, ValueError) as err:
        raise CliError(str(err)) from None
    if args.json:
        print(
            json.dumps(
                {
                    "seconds": result.seconds,
                    "plans": [p.skeleton for p in result.plans],
                }
            )
        )
        return
    for i, plan in enumerate(result.plans, start=1):
        print(f"{i:4d}  [{len(plan)}]  {plan}")
    print(
        f"{len(result.plans)} task plans in {result.seconds:.3f} s"
        + (" (all there are)" if result.exhausted else "")
    )


def _problem_from_args(args: argparse.Namespace) -> Problem:
    from services.planner.problems import SamplingFailed, UnknownProblemSet, generate_problem

    if args.problem:
        if args.problem_set or args.seed is not None:
            raise CliError("give either a problem file or --problem-set/--seed, not both")
        return load(Problem, args.problem)
    if not args.problem_set or args.seed is None:
        raise CliError("give a problem file, or both --problem-set and --seed")
    try:
        return generate_problem(args.problem_set, args.seed)
    except (UnknownProblemSet, ValueError, SamplingFailed) as err:
        raise CliError(str(err)) from None


def _scorer(args: argparse.Namespace):
    from services.planner.scoring import BaselineScorer, OracleScorer

    if args.planner in (PlannerName.BASELINE, PlannerName.BASELINE_PAPER):
        return BaselineScorer(name=args.planner)
    if args.planner == PlannerName.PIGI:
        if bool(args.scorer_url) == bool(args.model):
            raise CliError("--planner pigi needs exactly one of --scorer-url URL or --model PATH")
        if args.scorer_url:
            from services.planner.remote_scorer import HttpScorer

            return HttpScorer(args.scorer_url)
        from services.scorer.cli import load_scorer

        try:
            return load_scorer(args.model)
        except (OSError, ValueError, KeyError) as err:
            raise CliError(f"--model {args.model}: cannot load: {err}") from None
    if args.planner == PlannerName.ORACLE:
        if not args.labels:
            raise CliError("--planner oracle needs --labels FILE")
        try:
            return OracleScorer.from_file(args.labels)
        except ValueError as err:
            raise CliError(str(err)) from None
    raise CliError(f"--planner: unknown planner {args.planner!r}")


def _plan_config(args: argparse.Namespace):
    """`pigi plan`'s PlannerConfig, from its flags (unset ones take the planner's defaults)."""
    from services.planner.batch_sorted import PlannerConfig

    return PlannerConfig.from_options(
        planner=args.planner,
        k=args.k,
        plan_seconds=args.plan_seconds,
        plan_attempts=args.plan_attempts,
        max_seconds=args.max_seconds,
        seed=args.refine_seed,
        precheck=args.precheck,
        demote=args.demote,
        first_draws=args.first_draws,
        early_retries=args.early_retries,
    )


class PlanProgress:
    """`pigi plan`'s lines as the planner goes: each plan it starts refining, and how each
    refinement ended. With `--first-draws` a search stops after its turn and goes on later:
    a plan started while the one before it has not ended says that one stopped, and a
    stopped plan's next turn, after others, says it goes on."""

    def __init__(self, out=None) -> None:
        self.out = out
        self._pending: set[str] = set()  # started, not ended
        self._last: str | None = None

    def _print(self, line: str) -> None:
        print(line, file=self.out, flush=True)

    def started(self, i: int, score: float, task_plan) -> None:
        key = task_plan.skeleton
        if key == self._last and key in self._pending:
            return  # its next turn, nothing between
        if self._last in self._pending:
            self._print("     stopped: its turn's draws are spent; it goes on later")
        verb = "going on with" if key in self._pending else "refining"
        self._pending.add(key)
        self._last = key
        self._print(f"{i:3d}  score {score:.2f}  {verb} {task_plan}")

    def finished(self, record) -> None:
        self._pending.discard(record.plan)
        # The reason is rendered from the typed attempt; it names the status when it failed.
        self._print(f"     {record.reason} ({record.seconds:.2f} s)")


def _plan(args: argparse.Namespace) -> None:
    from services.planner.batch_sorted import plan
    from shared.schemas.outcome import AttemptStatus

    problem = _problem_from_args(args)
    scorer = _scorer(args)
    config = _plan_config(args)
    print(
        f"{problem.problem_set} seed {problem.seed}: goal {' '.join(map(str, problem.goal))}; "
        f"planner {scorer.name}, k={args.k}" + ("" if config.precheck else ", no precheck"),
        flush=True,
    )

    progress = PlanProgress()
    try:
        solution = plan(
            problem, scorer, config, on_attempt=progress.finished, on_start=progress.started
        )
    except KeyError as err:
        raise CliError(str(err).strip("'\"")) from None
    s = solution.statistics
    if s.scorer_unavailable:
        print("warning: the scorer could not be reached; plans were refined in baseline order")
    left = sum(a.status == AttemptStatus.STOPPED for a in s.attempts)
    print(
        f"{'solved' if s.success else 'not solved'}: {len(s.attempts) - left} plans refined"
        + (f" ({left} more stopped part way)" if left else "")
        + f", {s.infeasible_refined} infeasible before the solution; task planning "
        f"{s.task_planning_seconds:.2f} s, scoring {s.scoring_seconds:.2f} s, refinement "
        f"{s.refinement_seconds:.2f} s, total {s.total_seconds:.2f} s"
    )
    if args.out:
        dump(solution, args.out)
        print(f"solution -> {args.out}")
    if not s.success:
        raise SystemExit(1)


def _validate(args: argparse.Namespace) -> None:
    from services.planner.validator import Violation, validate
    from shared.schemas.solution import Solution

    solution = load(Solution, args.solution)
    try:
        validate(solution)
    except Violation as err:
        print(f"invalid: {err}")
        raise SystemExit(1) from None
    print(
        f"valid: {solution.plan} ({len(solution.segments)} segments, "
        f"{sum(len(s) for s in solution.segments)} waypoints)"
    )


def _replay(args: argparse.Namespace) -> None:
    import time
    from pathlib import Path

    from services.renderer.animation import EncoderMissing, ffmpeg
    from services.renderer.camera import CameraSpec
    from services.renderer.replay import ReplayOptions, render_replay
    from shared.schemas.solution import Solution

    out = Path(args.out)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise CliError(f"--out: write a .gif or an .mp4, not {out.name!r}")
    if out.suffix.lower() == ".mp4" and ffmpeg() is None:
        raise CliError(str(EncoderMissing.for_mp4()))
    solution = load(Solution, args.solution)
    camera = args.camera
    if camera is not None and camera.endswith(".json"):
        camera = load(CameraSpec, camera)
    options = ReplayOptions(
        fps=args.fps,
        seconds=args.seconds,
        width=args.width,
        height=args.height,
        preset=args.preset,
        camera=camera,
    )
    start = time.perf_counter()
    try:
        result = render_replay(solution, options)
    except KeyError as err:
        raise CliError(f"--camera/--preset: {err.args[0]}") from None
    try:
        data = result.mp4() if out.suffix.lower() == ".mp4" else result.gif()
    except EncoderMissing as err:
        raise CliError(str(err)) from None
    out.write_bytes(data)
    cam = result.camera
    print(
        f"{len(result.frames)} frames ({result.seconds:g} s at {result.fps:g} fps) of "
        f"{result.waypoints} waypoints from camera {cam.name!r} ({cam.width}x{cam.height}) "
        f"in {time.perf_counter() - start:.1f} s -> {out} ({len(data) / 1e6:.2f} MB)"
    )
    if result.violation:
        print(f"marked invalid: {result.violation}")


def _generate(args: argparse.Namespace) -> None:
    from services.planner.batch_sorted import PlannerConfig
    from services.planner.dataset.generate import GenerateConfig, generate
    from services.planner.dataset.labels import MARGIN
    from services.planner.dataset.seeds import SeedRangeError, parse_seeds
    from services.planner.problems import PROBLEM_SETS
    from shared.schemas.dataset import RecordStatus

    if args.problem_set not in PROBLEM_SETS:
        raise CliError(
            f"--problem-set: unknown problem set {args.problem_set!r}; "
            f"choose one of {', '.join(PROBLEM_SETS)}"
        )
    try:
        seeds = parse_seeds(args.seeds, args.n)
    except SeedRangeError as err:
        raise CliError(str(err)) from None
    config = GenerateConfig(
        problem_set=args.problem_set,
        labels=args.labels,
        planner=PlannerConfig.from_options(
            k=args.k,
            plan_seconds=args.plan_seconds,
            plan_attempts=args.plan_attempts,
            max_seconds=args.problem_seconds,
        ),
        margin=MARGIN if args.margin is None else args.margin,
        workers=args.workers,
    )
    retry = frozenset(RecordStatus(s) for s in args.retry or () if s != STALE)
    summary = generate(config, seeds, args.out, retry=retry, stale=STALE in (args.retry or ()))
    print(
        json.dumps(
            {
                k: summary[k]
                for k in (
                    "problems",
                    "status",
                    "positives",
                    "negatives",
                    "unlabelled",
                    "label_noise",
                )
            }
        )
    )


def _recheck(args: argparse.Namespace) -> None:
    from pathlib import Path

    from services.planner.batch_sorted import PlannerConfig
    from services.planner.dataset import store
    from services.planner.dataset.recheck import RecheckConfig, Selection, recheck
    from services.scorer.checkpoint import checkpoint_sha256
    from services.scorer.cli import load_scorer

    if not store.records_path(Path(args.dataset)).exists():
        raise CliError(f"--dataset: no {store.RECORDS} in {args.dataset}")
    select = (
        Selection.UNSPENT
        if args.unspent
        else Selection.UNATTEMPTED
        if args.unattempted
        else Selection.TOP
    )
    flag = f"--{select.value}"
    if select == Selection.TOP and args.model is None:
        raise CliError("--model: required to choose the plans (or --unspent, --unattempted)")
    if select != Selection.TOP and args.model is not None:
        raise CliError(f"{flag}: chooses the plans itself; drop --model")
    if select != Selection.TOP and args.top is not None:
        raise CliError(f"--top: an {flag} pass takes every such plan; drop --top")
    top = TOP_PLANS if args.top is None else args.top
    scorer = None
    if select != Selection.TOP:
        name = args.name or f"{select.value} seed {args.seed}"
    else:
        try:
            digest = checkpoint_sha256(args.model)[:12]
            scorer = load_scorer(args.model)
        except (OSError, ValueError, KeyError) as err:
            raise CliError(f"--model {args.model}: cannot load: {err}") from None
        name = args.name or f"{Path(args.model).name}@{digest} top {top} seed {args.seed}"
    config = RecheckConfig(
        name=name,
        top=top,
        seed=args.seed,
        planner=PlannerConfig.from_options(
            plan_seconds=args.plan_seconds, plan_attempts=args.plan_attempts
        ),
        workers=args.workers,
        select=select,
    )
    print(json.dumps({name: recheck(config, Path(args.dataset), scorer)}))


SERVICES = ("renderer", "scorer", "planner")
TOP_PLANS = 3  # `recheck`: a model's first plans per problem, by default
STALE = "stale"  # `generate --retry stale`: records whose problem the generator no longer makes
DEFAULT_PORTS = {"renderer": 8003, "scorer": 8004, "planner": 8002}


def _serve(args: argparse.Namespace) -> None:
    port = args.port or DEFAULT_PORTS[args.service]
    if args.service == "planner":
        from services.planner.api import serve
        from services.planner.api.settings import Settings

        print(f"planner API on http://{args.host}:{port} (OpenAPI at /docs)", flush=True)
        serve(Settings(), host=args.host, port=port)
        return
    if args.service == "scorer":
        from pathlib import Path

        from services.scorer.api import serve
        from services.scorer.settings import Settings

        overrides = {"model_path": Path(args.model)} if args.model else {}
        if args.renderer_url:
            overrides["renderer_url"] = args.renderer_url
        settings = Settings(**overrides)
        if settings.model_path is None or not Path(settings.model_path).exists():
            raise CliError(f"--model: no checkpoint at {settings.model_path}")
        print(f"scorer on http://{args.host}:{port} (OpenAPI at /docs)", flush=True)
        serve(settings, host=args.host, port=port)
        return
    if args.service == "renderer":
        from services.renderer.api import serve
        from services.renderer.settings import Settings

        print(f"renderer on http://{args.host}:{port} (OpenAPI at /docs)", flush=True)
        serve(Settings(), host=args.host, port=port)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pigi", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    gen = sub.add_parser("generate-problem", help="generate a problem of a problem set")
    gen.add_argument("--problem-set", required=True)
    gen.add_argument("--seed", type=non_negative, required=True)
    gen.add_argument("--out", required=True, help="where to write the problem JSON")
    gen.set_defaults(run=_generate_problem)

    plans = sub.add_parser("task-plans", help="list the top-k task plans of a problem (K*)")
    plans.add_argument("problem", help="problem JSON file")
    plans.add_argument("--k", type=positive, default=100)
    plans.add_argument("--json", action="store_true", help="print JSON instead of a table")
    plans.set_defaults(run=_task_plans)

    run = sub.add_parser("plan", help="solve a problem with the batch-sorted TAMP planner")
    run.add_argument("problem", nargs="?", help="problem JSON file (or use --problem-set/--seed)")
    run.add_argument("--problem-set")
    run.add_argument("--seed", type=non_negative)
    run.add_argument(
        "--planner",
        default=PlannerName.BASELINE.value,
        choices=[p.value for p in PlannerName],
        help="baseline (length order), baseline-paper (the same, without the opening "
        "precheck), pigi (the model's order) or oracle (--labels first)",
    )
    run.add_argument("--labels", help="oracle label file")
    run.add_argument("--scorer-url", help="pigi: the scorer service, e.g. http://127.0.0.1:8004")
    run.add_argument("--model", help="pigi: a checkpoint to score with in-process")
    run.add_argument("--k", type=positive, default=100)
    run.add_argument(
        "--plan-seconds",
        type=positive_float,
        help="refinement time budget per task plan (default: the refiner's, 20 s)",
    )
    run.add_argument(
        "--plan-attempts",
        type=positive,
        help="refinement sample budget per task plan (default: the refiner's, 30)",
    )
    run.add_argument(
        "--first-draws",
        type=positive,
        help="draws a plan's search makes in one turn; a plan not refined in them waits, its "
        "search stopped, and goes on later from there: with odds (pigi, oracle) once they "
        "beat the next plan's score (default: the whole budget at once)",
    )
    run.add_argument("--max-seconds", type=positive_float, help="overall time cap")
    run.add_argument(
        "--precheck",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the opening precheck before sampling (default: on, off for baseline-paper)",
    )
    run.add_argument(
        "--demote",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="refine plans that would meet a failure again (its action, with the doors and "
        "items it blamed as they were) after the others (default: on, off for baseline-paper)",
    )
    run.add_argument(
        "--early-retries",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="pigi, oracle: try a plan that failed in sampling again as soon as its odds "
        "after the failure beat the next plan's score (default: on; off: after every "
        "first try)",
    )
    run.add_argument("--refine-seed", type=non_negative, default=0)
    run.add_argument("--out", help="where to write the solution JSON")
    run.set_defaults(run=_plan)

    check = sub.add_parser("validate", help="replay a solution and check it independently")
    check.add_argument("solution", help="solution JSON file")
    check.set_defaults(run=_validate)

    show = sub.add_parser(
        "replay", help="draw a solution as an animated GIF (or MP4) of the robot carrying it out"
    )
    show.add_argument("solution", help="solution JSON file")
    show.add_argument("--out", required=True, help="replay.gif, or replay.mp4 (needs ffmpeg)")
    show.add_argument(
        "--camera",
        help="a camera of the preset by name (default: its first, framing the robot's path "
        "too), or a camera spec JSON file",
    )
    show.add_argument("--preset", help="camera preset (default: the problem set's)")
    show.add_argument("--width", type=positive, help="frame width (default 320)")
    show.add_argument("--height", type=positive, help="frame height (default 240)")
    show.add_argument("--fps", type=positive_float, default=10.0)
    show.add_argument("--seconds", type=positive_float, default=10.0, help="duration")
    show.set_defaults(run=_replay)

    gen_data = sub.add_parser("generate", help="label problems for training (resumable)")
    gen_data.add_argument("--problem-set", required=True)
    gen_data.add_argument("--n", type=positive, required=True, help="number of problems")
    gen_data.add_argument("--seeds", default="0:", help="'0:' (from 0), '10:40' or '3,5,8'")
    gen_data.add_argument("--workers", type=non_negative, default=2)
    gen_data.add_argument("--out", required=True, help="dataset directory")
    gen_data.add_argument("--labels", choices=["paper", "refined"], default="paper")
    gen_data.add_argument("--k", type=positive, default=100)
    gen_data.add_argument("--plan-seconds", type=positive_float, help="default: the refiner's")
    gen_data.add_argument("--plan-attempts", type=positive, help="default: the refiner's")
    gen_data.add_argument(
        "--problem-seconds",
        type=positive_float,
        default=300.0,
        help="time cap per problem; over it the problem is recorded as timeout",
    )
    gen_data.add_argument(
        "--margin",
        type=non_negative,
        help="--labels refined: candidates past the solution's rank refined on their own "
        "(default 10)",
    )
    gen_data.add_argument(
        "--retry",
        action="append",
        choices=["timeout", "crashed", STALE],
        help="label again the seeds recorded with this status, or (stale) whose stored "
        "problem is no longer the one the generator makes (repeatable)",
    )
    gen_data.set_defaults(run=_generate)

    again = sub.add_parser(
        "recheck",
        help="refine once more the plans a model ranks first in each solved problem of a "
        "dataset (or, with --unspent, the negatives that gave up with draws unspent; with "
        "--unattempted, the plans never refined), and relabel them (resumable)",
    )
    again.add_argument("--dataset", required=True, help="dataset directory")
    again.add_argument("--model", help="PIGINet checkpoint choosing the plans")
    which = again.add_mutually_exclusive_group()
    which.add_argument(
        "--unspent",
        action="store_true",
        help="instead of a model's first plans: every negative whose latest try (its "
        "refinement or last recheck) gave up with draws unspent (status failure)",
    )
    which.add_argument(
        "--unattempted",
        action="store_true",
        help="instead of a model's first plans: every plan the labelling never refined "
        "(label source unattempted; hours on fridge-to-fridge)",
    )
    again.add_argument(
        "--top", type=positive, help=f"a model's plans per problem (default {TOP_PLANS})"
    )
    again.add_argument(
        "--seed", type=non_negative, default=4, help="refinement samples (labelling used 3)"
    )
    again.add_argument("--name", help="the pass's name (default: model, digest, top, seed)")
    again.add_argument("--workers", type=non_negative, default=2)
    again.add_argument("--plan-seconds", type=positive_float, help="default: the refiner's")
    again.add_argument("--plan-attempts", type=positive, help="default: the refiner's")
    again.set_defaults(run=_recheck)

    serve = sub.add_parser("serve", help="run a service over HTTP")
    serve.add_argument("service", choices=SERVICES)
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument(
        "--port", type=port, help="default: planner 8002, renderer 8003, scorer 8004"
    )
    serve.add_argument("--model", help="scorer: checkpoint to serve")
    serve.add_argument("--renderer-url", help="scorer: fetch images from this renderer")
    serve.set_defaults(run=_serve)

    from services.evaluation.cli import add_evaluate_parser
    from services.evaluation.studies_cli import add_study_parsers
    from services.scorer.cli import add_calibrate_parser, add_ensemble_parser, add_train_parser
    from services.stack.cli import add_commands

    add_train_parser(sub)
    add_ensemble_parser(sub)
    add_calibrate_parser(sub)
    add_evaluate_parser(sub)
    add_study_parsers(sub)
    add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except (CliError, SchemaError) as err:
        print(f"pigi {args.command}: error: {err}", file=sys.stderr)
        return 2
    except ValueError as err:  # the scorer's trainer reports bad input this way
        if args.command not in ("train", "ensemble", "calibrate"):
            raise
        print(f"pigi {args.command}: error: {err}", file=sys.stderr)
        return 2
    except SystemExit as done:
        return done.code if isinstance(done.code, int) else 1
    return 0


def entry() -> None:
    """The `pigi` console script."""
    try:
        code = main()
    except SystemExit as done:  # argparse: usage errors and --help
        code = done.code if isinstance(done.code, int) else 2
    sys.stdout.flush()
    sys.stderr.flush()
    # OMPL's nanobind bindings print spurious "leaked" warnings during interpreter
    # shutdown; a finished command has nothing left to clean up, so skip it.
    os._exit(code)


if __name__ == "__main__":
    entry()
