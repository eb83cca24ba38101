"""`pigi evaluate-ablations` and `pigi evaluate-generalisation`: model studies (resumable)."""

from __future__ import annotations

import argparse
from pathlib import Path

from services.cli.arguments import (
    CliError,
    non_negative,
    non_negative_float,
    positive,
    positive_float,
)


def _study(args: argparse.Namespace):
    from services.evaluation.study import Budget, Study

    for ds in args.dataset:
        if not (Path(ds) / "problems.jsonl.gz").exists():
            raise CliError(f"--dataset {ds}: no problems.jsonl.gz there (run pigi generate)")
    budget = Budget(
        epochs=args.epochs,
        max_minutes=args.max_minutes,
        seed=args.seed,
        threads=args.threads,
        max_len=args.max_len,
        irrelevant_per_problem=args.irrelevant_per_problem,
        select=args.select,
        loss=args.loss,
        batch_problems=args.batch_problems,
        balance_datasets=args.balance_datasets,
        step_weight=args.step_loss,
        calibrate=not args.no_calibrate,
        # context_once and plan_causal only when asked: rows made before the options keep
        # their signature
        model={"door_poses": args.door_poses, "plan_values": args.plan_values}
        | ({"context_once": True} if args.context_once else {})
        | ({"plan_causal": True} if args.plan_causal else {}),
    )
    return Study(
        datasets=tuple(args.dataset),
        out=Path(args.out),
        checkpoints=Path(args.checkpoints),
        budget=budget,
        progress=not args.quiet,
    )


def _words(text: str | None) -> list[str] | None:
    return [w.strip() for w in text.split(",") if w.strip()] if text else None


def _ablations(args: argparse.Namespace) -> None:
    from services.evaluation.ablations import run_ablations, table

    try:
        rows = run_ablations(_study(args), _words(args.variants))
    except ValueError as e:
        raise CliError(str(e)) from None
    print(table(rows))
    print(f"figure: {Path(args.out) / 'ablations.png'}")


def _generalisation(args: argparse.Namespace) -> None:
    from services.evaluation.generalisation import run_generalisation, table

    try:
        rows = run_generalisation(_study(args), _words(args.assets))
    except ValueError as e:
        raise CliError(str(e)) from None
    print(table(rows))
    print(f"figure: {Path(args.out) / 'generalisation.png'}")


def _common(p: argparse.ArgumentParser) -> None:
    from services.evaluation.study import Budget
    from services.scorer.loss_names import LOSSES
    from services.scorer.metrics import SELECTABLE

    b = Budget()
    p.add_argument("--dataset", action="append", required=True, help="dataset dir (repeat)")
    p.add_argument("--out", default="docs/results", help="where the JSON and the PNG go")
    p.add_argument("--checkpoints", default="models/studies", help="the study's models")
    p.add_argument("--epochs", type=positive, default=b.epochs)
    p.add_argument("--max-minutes", type=positive_float, default=b.max_minutes,
                   help="training time cap per model (the same for every model)")  # fmt: skip
    p.add_argument("--seed", type=int, default=b.seed)
    p.add_argument("--threads", type=positive, help="torch CPU threads")
    p.add_argument("--max-len", type=positive, default=b.max_len)
    p.add_argument("--irrelevant-per-problem", type=non_negative, default=b.irrelevant_per_problem)
    p.add_argument("--select", choices=list(SELECTABLE), default=b.select,
                   help="validation metric that keeps each model's checkpoint")  # fmt: skip
    p.add_argument("--loss", choices=LOSSES, default=b.loss)
    p.add_argument("--batch-problems", type=positive, default=b.batch_problems)
    p.add_argument("--door-poses", action="store_true", help="as pigi train (every model)")
    p.add_argument("--plan-values", action="store_true", help="as pigi train (every model)")
    p.add_argument("--context-once", action="store_true", help="as pigi train (every model)")
    p.add_argument("--plan-causal", action="store_true", help="as pigi train (every model)")
    p.add_argument("--step-loss", type=non_negative_float, default=b.step_weight,
                   metavar="WEIGHT", help="as pigi train (every model)")  # fmt: skip
    p.add_argument("--balance-datasets", action="store_true", help="as pigi train (every model)")
    p.add_argument("--no-calibrate", action="store_true", help="as pigi train (every model)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def add_study_parsers(subparsers) -> None:
    a = subparsers.add_parser(
        "evaluate-ablations",
        help="validation accuracy of the full model and its --no-images/--no-init/--no-values "
        "ablations (ablations.json, ablations.png; resumable)",
    )
    _common(a)
    a.add_argument("--variants", help="comma list (default: full,no-images,no-init,no-values)")
    a.set_defaults(run=_ablations)
    g = subparsers.add_parser(
        "evaluate-generalisation",
        help="leave-one-asset-out: accuracy on seen vs held-out-asset problems "
        "(generalisation.json, generalisation.png; resumable)",
    )
    _common(g)
    g.add_argument("--assets", help="comma list of asset ids (default: 3 food + 3 fridge, "
                   "the ones most goals involve)")  # fmt: skip
    g.set_defaults(run=_generalisation)
