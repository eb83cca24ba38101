"""`pigi evaluate`: the planners on held-out problems, with results, summary and figures."""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from services.cli.arguments import CliError, bounded_int, positive, positive_float, unit_interval
from shared.schemas.limits import MAX_SEED

if TYPE_CHECKING:
    from services.evaluation.run import EvaluateConfig


def _evaluate(args: argparse.Namespace) -> None:
    from services.evaluation.report import write
    from services.evaluation.run import MAX_SECONDS, EvaluateConfig, evaluate, mismatch
    from services.planner.batch_sorted import THRESHOLD, PlannerConfig
    from services.planner.problems import PROBLEM_SETS
    from shared.schemas.outcome import PlannerName

    if args.problem_set not in PROBLEM_SETS:
        raise CliError(
            f"--problem-set: unknown problem set {args.problem_set!r}; "
            f"choose one of {', '.join(PROBLEM_SETS)}"
        )
    known = [p.value for p in PlannerName]
    planners = tuple(dict.fromkeys(p.strip() for p in args.planners.split(",") if p.strip()))
    unknown = [p for p in planners if p not in known]
    if unknown or not planners:
        raise CliError(f"--planners: unknown planner {unknown[0] if unknown else '(none)'!r}; "
                       f"choose from {', '.join(known)}")  # fmt: skip
    if args.via == "http" and not args.planner_url:
        raise CliError("--via http needs --planner-url URL (the planner API)")
    if args.via == "process" and "pigi" in planners:
        if not args.model:
            raise CliError("--planners pigi in-process needs --model PATH")
        if not Path(args.model).exists():
            raise CliError(f"--model: no checkpoint at {args.model}")
    config = EvaluateConfig(
        problem_set=args.problem_set,
        n=args.n,
        out=Path(args.out),
        planners=planners,
        model=args.model,
        via=args.via,
        planner_url=args.planner_url,
        workers=args.workers,
        planner=PlannerConfig.from_options(
            max_seconds=args.max_seconds or MAX_SECONDS,
            threshold=THRESHOLD if args.threshold is None else args.threshold,
            first_draws=args.first_draws,
            early_retries=args.early_retries,
            seed=args.refine_seed,
        ),
    )
    config = replace(config, oracle_labels=_given_labels(args, config))
    if (why := mismatch(config)) is not None:
        raise CliError(f"--out: {why}")
    from services.planner.dataset.generate import code_version

    code = code_version()  # before the run: what the rows are made by
    if older := _other_code(config, code):
        print(f"pigi evaluate: note: {config.out} holds rows made by code {older}, and this is "
              f"{code}: they are kept as they are (an empty --out remakes them)",
              file=sys.stderr)  # fmt: skip
    rows = evaluate(config, progress=not args.quiet)
    summary = write(args.problem_set, rows, list(planners), config.out, _command(args), code)
    print((config.out / "summary.md").read_text())
    if summary["problems"] == 0:
        raise CliError("no problem has a row for every planner")


def _other_code(config: EvaluateConfig, code: str) -> str:
    """The code versions, other than `code`, of the rows already in `config.out` for its
    set ('' when none): a resumed run keeps them, so a reader should know (a refiner change
    makes the same planner plan otherwise)."""
    from services.evaluation.run import read_rows

    rows = read_rows(config.out / "results.jsonl")
    older = {r.get("code") for r in rows if r["problem_set"] == config.problem_set}
    return ", ".join(sorted(str(c) for c in older - {code}))


def _given_labels(
    args: argparse.Namespace, config: EvaluateConfig
) -> dict[str, dict[str, float]] | None:
    """The Oracle's labels from `--oracle-labels`, with an entry for every problem of
    `config`; None when not given."""
    from services.planner.scoring import read_labels

    if args.oracle_labels is None:
        return None
    if "oracle" not in config.planners:
        raise CliError("--oracle-labels: the labels are the Oracle's; add oracle to --planners")
    try:
        labels = read_labels(Path(args.oracle_labels))
    except ValueError as error:
        raise CliError(f"--oracle-labels: {error}") from None
    missing = [key for key in config.label_keys() if key not in labels]
    if missing:
        raise CliError(
            f"--oracle-labels: {args.oracle_labels} has no labels for {missing[0]}"
            + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
        )
    return labels


def _command(args: argparse.Namespace) -> str:
    """The command that reproduces this evaluation, for summary.md."""
    words = ["pigi", "evaluate", "--problem-set", args.problem_set, "--n", str(args.n)]
    words += ["--planners", args.planners, "--out", args.out]
    if args.model:
        words += ["--model", args.model]
    if args.via == "http":
        words += ["--via", "http", "--planner-url", args.planner_url]
    if args.workers != 1:
        words += ["--workers", str(args.workers)]
    if args.max_seconds:
        words += ["--max-seconds", str(args.max_seconds)]
    if args.threshold is not None:
        words += ["--threshold", str(args.threshold)]
    if args.first_draws is not None:
        words += ["--first-draws", str(args.first_draws)]
    if not args.early_retries:
        words += ["--no-early-retries"]
    if args.refine_seed:
        words += ["--refine-seed", str(args.refine_seed)]
    if args.oracle_labels:
        words += ["--oracle-labels", args.oracle_labels]
    return shlex.join(words)


def add_evaluate_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "evaluate",
        help="baseline-paper, baseline, PIGI and Oracle on held-out problems (resumable)",
    )
    p.add_argument("--problem-set", required=True)
    p.add_argument("--n", type=positive, default=50, help="problems, from the test seed range")
    p.add_argument(
        "--planners",
        default="baseline-paper,baseline,pigi,oracle",  # services.evaluation.run.PLANNERS
        help="comma list of baseline-paper (the paper's: no opening precheck), baseline "
        "(with it), pigi, oracle (default: %(default)s)",
    )
    p.add_argument("--out", required=True, help="results directory, e.g. docs/results/<set>/")
    p.add_argument("--model", help="pigi in-process: the checkpoint")
    p.add_argument("--via", choices=["process", "http"], default="process")
    p.add_argument("--planner-url", help="--via http: the planner API, e.g. http://127.0.0.1:8002")
    p.add_argument("--workers", type=positive, default=1, help="problems evaluated at once")
    p.add_argument("--max-seconds", type=positive_float, help="cap per problem and planner")
    p.add_argument(
        "--threshold",
        type=unit_interval,
        help="scores below it are set aside until the batches run out (default: the "
        "planner's, 0.5)",
    )
    p.add_argument(
        "--first-draws",
        type=positive,
        help="every planner: draws a plan's search makes in one turn, a plan not refined "
        "in them going on later from where it stopped (default: off)",
    )
    p.add_argument(
        "--early-retries",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="pigi and oracle: a plan that failed in sampling is tried again as soon as its "
        "odds after the failure beat the next plan's score (default: on; off: after every "
        "first try)",
    )
    p.add_argument(
        "--refine-seed",
        type=bounded_int(0, MAX_SEED, "a seed"),
        default=0,
        help="every planner: the refinement draws' seed (default: %(default)s)",
    )
    p.add_argument(
        "--oracle-labels",
        help="the Oracle refines by this oracle_labels.json (another run's) and no Baseline "
        "runs to label for it; with another --refine-seed, an Oracle that knows which plans "
        "are feasible but not how this run's draws fall",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_evaluate)
    return p
