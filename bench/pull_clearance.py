"""Does a pull's clearance (`shared/domain/door_arcs.py`) tell the pulls that fail against a
sibling door from those that refine? Read off a dataset's labels; nothing is refined.

Each labelled plan that reached sampling gives its pulls' clearances, given the plan's
earlier pulls. Pulls of plans that refined are one group; pulls at which a plan's
refinement failed with a door of the same body among the parts it blamed (`colliding`) are
the other. The bench reports both groups' quantiles and the AUROC of "nearer means it
fails" (over all pulls, and over those with an open sibling at all), and, for the model's
hardest case, the same actions in two orders with one refining and one failing in
sampling: how often the plan whose pulls' clearances sum higher (each capped at `CAP`) is
the one that refined.

Usage: python bench/pull_clearance.py --dataset data/fridge-to-fridge [--problems 300]
           [--out bench/results/pull_clearance_fridge-to-fridge.json]

The figure goes beside the JSON (`.png`).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
from bench_output import emit, save_figure
from tqdm import tqdm

from services.cli.arguments import positive
from services.planner.dataset.generate import code_version
from services.scorer.data import read_records
from shared.domain.door_arcs import FAR, pull_clearance, pulls_before
from shared.schemas import Problem, TaskPlan
from shared.schemas.dataset import LabelledPlan
from shared.schemas.outcome import AttemptStatus

CAP = 0.3  # metres: a pull's share of a plan's sum stops here (past the failing pulls' most)
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def clearances(problem: Problem, plan: TaskPlan) -> dict[int, float]:
    """Each pull's clearance by its index in the plan, given the pulls before it."""
    out: dict[int, float] = {}
    for i, (door, before) in pulls_before(plan.actions).items():
        body_name, _, door_name = door.partition("::")
        body = problem.scene.body(body_name)
        link = next(d for d in body.doors if d.name == door_name)
        out[i] = pull_clearance(body, link, before)
    return out


def sampled(plan: LabelledPlan) -> bool:
    return plan.outcome is not None and plan.outcome != AttemptStatus.PRECHECK


def auroc(failing: list[float], refining: list[float]) -> float | None:
    """P(a failing pull is nearer than a refining one), ties half."""
    if not failing or not refining:
        return None
    f, r = np.asarray(failing)[:, None], np.asarray(refining)[None, :]
    return round(float(((f < r) + 0.5 * (f == r)).mean()), 3)


def quantiles(xs: list[float]) -> dict[str, float]:
    return {str(q): round(float(np.quantile(xs, q)), 3) for q in QUANTILES} if xs else {}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--problems", type=positive, default=300, help="the dataset's first N")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    records = [r for r in read_records(args.dataset) if r.problem is not None]
    if not records:
        raise SystemExit(f"--dataset {args.dataset}: no problems")
    records = records[: args.problems]
    refining: list[float] = []
    failing: list[float] = []
    pairs = {"right": 0, "wrong": 0, "tied": 0}
    for record in tqdm(records, desc="problems", unit="problem"):
        problem = record.problem
        orders: dict[tuple, list[tuple[int, float]]] = defaultdict(list)
        for lp in record.plans:
            if lp.label is None or (lp.label == 0 and not sampled(lp)):
                continue
            plan = TaskPlan.parse(lp.plan)
            seen = clearances(problem, plan)
            if lp.label == 1:
                refining += list(seen.values())
            elif lp.failed_action in seen:
                door = plan.actions[lp.failed_action].args[0]
                body = door.partition("::")[0]
                if any(p != door and p.partition("::")[0] == body for p in lp.colliding):
                    failing.append(seen[lp.failed_action])
            total = sum(min(c, CAP) for c in seen.values())
            orders[tuple(sorted(str(a) for a in plan.actions))].append((lp.label, total))
        for group in orders.values():
            for label_a, a in group:
                for label_b, b in group:
                    if label_a == 1 and label_b == 0:
                        key = "tied" if abs(a - b) < 1e-9 else "right" if a > b else "wrong"
                        pairs[key] += 1
    # both groups' pulls with an open sibling at all: does nearness tell them apart there?
    near_refining = [c for c in refining if c < FAR]
    near_failing = [c for c in failing if c < FAR]
    decided = pairs["right"] + pairs["wrong"]
    result = {
        "bench": "pull_clearance",
        "code": code_version(),
        "dataset": args.dataset,
        "problems": len(records),
        "refining_pulls": {"n": len(refining), "quantiles_m": quantiles(refining)},
        "failing_against_a_sibling": {"n": len(failing), "quantiles_m": quantiles(failing)},
        "auroc": auroc(failing, refining),
        "auroc_with_an_open_sibling": auroc(near_failing, near_refining),
        "failing_with_an_open_sibling": len(near_failing),
        "reordered_pairs": {
            **pairs,
            "right_of_decided": round(pairs["right"] / decided, 3) if decided else None,
        },
    }
    out = args.out or f"bench/results/pull_clearance_{Path(args.dataset).name}.json"
    emit(result, out)
    figure(refining, failing, Path(out).with_suffix(".png"), f"{args.dataset}: pull clearance")


def figure(refining: list[float], failing: list[float], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    bins = np.linspace(0, FAR, 41)
    ax.hist(
        refining, bins, density=True, alpha=0.6, label=f"pulls of refined plans ({len(refining)})"
    )
    ax.hist(
        failing, bins, density=True, alpha=0.6, label=f"pulls failed at a sibling ({len(failing)})"
    )
    ax.set_xlabel(f"clearance to open siblings, m (nothing open: {FAR})")
    ax.set_ylabel("density")
    save_figure(fig, ax, path, title)


if __name__ == "__main__":
    main()
