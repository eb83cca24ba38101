"""How far one refinement is from a label: pull-order twins refined again.

Two candidate plans of a problem that pull the same doors, in another order, before the
same picks and places are *twins*. Where a dataset labelled one twin feasible and the other
infeasible (each by one refinement, `--labels refined`), the bench refines both again
`--seeds` times with fresh draws and reports each side's share of successes, and how the
failures ended (action, sampler). Equal shares would mean the labels differ by the draws,
not by the order.

Usage: python bench/label_repeat.py --dataset data/table-to-fridge [--groups 20]
           [--seeds 3] [--attempts 30 --attempts 60] [--first-action-draws all
           --first-action-draws 6] [--out bench/results/label_repeat.json]

Each `--attempts` value is a refinement budget (draws over the whole plan), and each
`--first-action-draws` value how many of them the plan's first action may take (`all`,
today's refiner, or a number: 6 is the refiner before `Budget.first_action_draws`); every
combination is tried on the same twins and seeds, in one run. The figure goes beside the
JSON (`.png`).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from bench_output import emit, save_figure
from tqdm import tqdm

from services.cli.arguments import positive
from services.planner.dataset.generate import code_version
from services.planner.refinement.budget import Budget
from services.planner.refinement.refiner import Refiner
from services.scorer.data import Example, examples_from_records, read_records
from shared.schemas import ActionName, TaskPlan

SEED = 1000  # refinement seeds SEED, SEED + 1, ...: none a labelling pass used


def twins(example: Example) -> list[tuple[TaskPlan, TaskPlan]]:
    """(feasible, infeasible) pairs of one problem's refined plans that pull the same doors
    first, in another order, then do the same; plans a precheck refused are left out."""
    groups: dict[tuple, dict[int, TaskPlan]] = defaultdict(dict)
    prechecked = example.prechecked or [False] * len(example.plans)
    for plan, label, source, pre in zip(
        example.plans, example.labels, example.sources, prechecked, strict=True
    ):
        actions = list(plan.actions)
        pulls = 0
        while pulls < len(actions) and actions[pulls].name == ActionName.PULL:
            pulls += 1
        if pulls < 2 or pre or source not in ("refined", "solution"):
            continue
        key = (frozenset(map(str, actions[:pulls])), tuple(map(str, actions[pulls:])))
        groups[key].setdefault(label, plan)
    return [(g[1], g[0]) for g in groups.values() if len(g) == 2]


def refine_twins(pairs, seeds: int, budget: Budget) -> dict:
    tries = {"feasible": [0, 0], "infeasible": [0, 0]}
    failures: Counter = Counter()
    start = time.perf_counter()
    for example, (feasible, infeasible) in tqdm(pairs, desc=_label(budget), unit="pair"):
        with Refiner(example.problem, budget=budget) as refiner:
            for side, plan in (("feasible", feasible), ("infeasible", infeasible)):
                for k in range(seeds):
                    result = refiner.refine(plan, seed=SEED + k)
                    tries[side][0] += result.success
                    tries[side][1] += 1
                    if not result.success and result.failed_action is not None:
                        action = plan.actions[result.failed_action].name.value
                        sampler = result.sampler.value if result.sampler else None
                        failures[f"{side} {result.status.value} {action} {sampler}"] += 1
    return {
        "attempts": budget.attempts,
        "first_action_draws": budget.first_action_draws,
        "success": {side: _share(*counts) for side, counts in tries.items()},
        "failures": dict(failures.most_common()),
        "seconds": round(time.perf_counter() - start, 1),
    }


def _label(budget: Budget) -> str:
    first = budget.first_action_draws
    return f"{budget.attempts} draws" + ("" if first is None else f", first action {first}")


def _draws(text: str) -> int | None:
    """`all` (None: the whole budget) or a positive number of draws."""
    return None if text == "all" else positive(text)


def _share(refined: int, tries: int) -> dict:
    return {
        "refined": refined,
        "tries": tries,
        "share": round(refined / tries, 3) if tries else None,
    }


def figure(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    width = 0.38
    x = np.arange(len(rows))
    for i, side in enumerate(("feasible", "infeasible")):
        shares = [row["success"][side]["share"] or 0 for row in rows]
        ax.bar(x + (i - 0.5) * width, shares, width, label=f"labelled {side}")
    labels = [
        _label(Budget(attempts=r["attempts"], first_action_draws=r.get("first_action_draws")))
        for r in rows
    ]
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylim(0, 1)
    ax.set_ylabel("refined again, share of tries")
    save_figure(fig, ax, path, title)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--groups", type=int, default=20, help="twin pairs drawn (seed 0)")
    ap.add_argument("--seeds", type=int, default=3, help="refinements per plan and budget")
    ap.add_argument("--attempts", type=int, action="append", help="budgets (default: 30)")
    ap.add_argument(
        "--first-action-draws",
        type=_draws,
        action="append",
        help="the first action's share of the draws: 'all' (default) or a number",
    )
    ap.add_argument("--out", default="bench/results/label_repeat.json")
    args = ap.parse_args()
    examples = examples_from_records(read_records(args.dataset), tag=str(Path(args.dataset)))
    pairs = [(e, pair) for e in examples for pair in twins(e)]
    if not pairs:
        raise SystemExit(f"--dataset {args.dataset}: no twins with different labels")
    chosen = np.random.default_rng(0).choice(len(pairs), min(args.groups, len(pairs)), False)
    drawn = [pairs[i] for i in sorted(chosen)]
    budgets = [
        Budget(attempts=a, first_action_draws=f)
        for a in args.attempts or [Budget().attempts]
        for f in args.first_action_draws or [None]
    ]
    rows = [refine_twins(drawn, args.seeds, budget) for budget in budgets]
    result = {
        "bench": "label_repeat",
        "code": code_version(),
        "dataset": args.dataset,
        "twins_with_different_labels": len(pairs),
        "problems_with_them": len({e.key for e, _ in pairs}),
        "drawn": [f"{e.key} | {f} | {i}" for e, (f, i) in drawn],
        "seeds": args.seeds,
        "rows": rows,
    }
    emit(result, args.out)
    if args.out:
        figure(rows, Path(args.out).with_suffix(".png"), f"{args.dataset}: pull-order twins")


if __name__ == "__main__":
    main()
