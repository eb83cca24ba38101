"""`pigi`: generate problems, list their task plans (later: plan, serve, train ...)."""

from __future__ import annotations

import argparse
import json
import sys

from shared.schemas import Problem
from shared.schemas.io import SchemaError, dump, load


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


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


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _seed(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pigi", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    gen = sub.add_parser("generate-problem", help="generate a problem of a problem set")
    gen.add_argument("--problem-set", required=True)
    gen.add_argument("--seed", type=_seed, required=True)
    gen.add_argument("--out", required=True, help="where to write the problem JSON")
    gen.set_defaults(run=_generate_problem)

    plans = sub.add_parser("task-plans", help="list the top-k task plans of a problem (K*)")
    plans.add_argument("problem", help="problem JSON file")
    plans.add_argument("--k", type=_positive, default=100)
    plans.add_argument("--json", action="store_true", help="print JSON instead of a table")
    plans.set_defaults(run=_task_plans)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except (CliError, SchemaError) as err:
        print(f"pigi {args.command}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
