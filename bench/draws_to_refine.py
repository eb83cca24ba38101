"""How many draws a feasible plan's search takes to refine, refined again with fresh draws.

The planner's `first_draws` runs each plan's search in turns, and reads a search stopped
after d draws without refining as less likely feasible: `batch_sorted.stopped_odds`, in
which a feasible plan's search goes `FEASIBLE_HALF_DRAWS` more draws without refining half
the time. This bench measures that on a dataset's problems (training data, not the test
seeds): each drawn problem's solution, refined `--seeds` times with draws no labelling pass
used, and for each draw count d the share of tries not refined by then (the survival S(d)),
beside the model's 0.5 ** (d / FEASIBLE_HALF_DRAWS), and the share of tries that refine
within the whole budget.

Usage: python bench/draws_to_refine.py --dataset data/fridge-to-fridge [--problems 40]
           [--seeds 8] [--out bench/results/draws_to_refine_fridge-to-fridge.json]

The figure goes beside the JSON (`.png`).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from bench_output import emit, save_figure
from tqdm import tqdm

from services.cli.arguments import positive
from services.planner.batch_sorted import FEASIBLE_HALF_DRAWS
from services.planner.dataset.generate import code_version
from services.planner.refinement.refiner import Refiner
from services.scorer.data import read_records
from shared.schemas import TaskPlan
from shared.schemas.dataset import RecordStatus

SEED = 3000  # refinement seeds SEED, SEED + 1, ...: none a labelling or recheck pass used
POINTS = (5, 10, 15, 20, 25, 30)


def survival(draws: list[int | None], points=POINTS) -> dict[str, float]:
    """For each d in `points`, the share of tries not refined within d draws (a try that
    never refined counts as None)."""
    n = len(draws)
    return {str(d): round(sum(x is None or x > d for x in draws) / n, 3) for d in points}


def figure(rows: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    d = np.array(POINTS)
    ax.plot(d, [rows["survival"][str(x)] for x in d], "o-", label="measured")
    ax.plot(d, 0.5 ** (d / FEASIBLE_HALF_DRAWS), "--", label="the planner's model")
    ax.set_xlabel("draws made")
    ax.set_ylabel("share of tries not refined yet")
    ax.set_ylim(0, 1)
    save_figure(fig, ax, path, title)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--problems", type=positive, default=40, help="solved problems drawn")
    ap.add_argument("--seeds", type=positive, default=8, help="refinements per solution")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    records = [
        r
        for r in read_records(args.dataset)
        if r.status == RecordStatus.SOLVED and r.problem is not None and r.solution
    ]
    if not records:
        raise SystemExit(f"--dataset {args.dataset}: no solved problems")
    rng = np.random.default_rng(0)
    chosen = sorted(rng.choice(len(records), min(args.problems, len(records)), replace=False))
    draws: list[int | None] = []
    start = time.perf_counter()
    for i in tqdm(chosen, desc="solutions", unit="problem"):
        record = records[i]
        with Refiner(record.problem) as refiner:
            plan = TaskPlan.parse(record.solution)
            for k in range(args.seeds):
                result = refiner.refine(plan, seed=SEED + k)
                draws.append(result.attempts if result.success else None)
    refined = [x for x in draws if x is not None]
    rows = {
        "tries": len(draws),
        "refined": round(len(refined) / len(draws), 3),
        "median_draws_when_refined": float(np.median(refined)) if refined else None,
        "survival": survival(draws),
        "model": {str(d): round(0.5 ** (d / FEASIBLE_HALF_DRAWS), 3) for d in POINTS},
    }
    result = {
        "bench": "draws_to_refine",
        "code": code_version(),
        "dataset": args.dataset,
        "problems": [f"{records[i].problem_set}:{records[i].seed}" for i in chosen],
        "seeds": args.seeds,
        "seconds": round(time.perf_counter() - start, 1),
        **rows,
    }
    out = args.out or f"bench/results/draws_to_refine_{Path(args.dataset).name}.json"
    emit(result, out)
    figure(rows, Path(out).with_suffix(".png"), f"{args.dataset}: solutions refined again")


if __name__ == "__main__":
    main()
