"""How well any scorer can do against one-refinement labels: the validation plans refined again.

A clean label is one refinement (and, for some plans, a recheck): a feasible plan refines in
about 70% of tries, so its label says how one try's draws fell as much as what the plan can
do (`bench/label_repeat.py`). This bench takes the validation problems of a training split,
refines each plan that reached sampling in its labelling again `--seeds` times with fresh
draws, and scores two orders against the committed labels:

- the *odds scorer*: each plan's share of fresh successes (`odds`; a plan a precheck refused, and
  a negative by the irrelevant-object rule, scored 0: both are known before any draw), ties
  shorter first, as the planner breaks them. It knows what any scorer could learn, each
  plan's odds (up to `--seeds` tries' noise), and nothing of the labelling run's draws;
- `--model`, the same plans scored by a checkpoint, against the committed labels and against
  the labels the fresh tries give (a sampled plan positive when most of its tries refine).

Validation's targets (top-1, accuracy, AUROC) are reachable by a scorer only up to what the
odds scorer reaches against the same labels.

Usage: python bench/label_ceiling.py --dataset data/table-to-fridge --dataset
           data/fridge-to-fridge [--seeds 3] [--workers 2] [--model models/fridges.pt]
           [--rows bench/results/label_ceiling.rows.jsonl] [--out bench/results/label_ceiling.json]

Resumable: each problem's tries are appended to `--rows` as it finishes, and a rerun skips
the problems there (with the same seeds). The figure goes beside the JSON (`.png`).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from bench_output import emit
from tqdm import tqdm

from services.planner.dataset.generate import code_version
from services.planner.refinement.refiner import Refiner
from services.scorer.data import Example, split_by_problem
from services.scorer.metrics import Ranked, classification, planning
from services.scorer.train import dataset_of, load_examples
from shared.schemas.dataset import LabelSource

SEED = 2000  # refinement seeds SEED, SEED + 1, ...: none a labelling or recheck pass used
SAMPLED_SOURCES = {LabelSource.REFINED, LabelSource.SOLUTION, LabelSource.REFINEMENT_FAILED}


def sampled(example: Example) -> list[int]:
    """The plans whose label came from a refinement that reached sampling."""
    prechecked = example.prechecked or [False] * len(example.plans)
    return [
        i
        for i, (source, pre) in enumerate(zip(example.sources, prechecked, strict=True))
        if source in SAMPLED_SOURCES and not pre
    ]


def refine_again(example: Example, seeds: int) -> dict:
    """One problem's sampled plans, each refined `seeds` times with fresh draws."""
    start = time.perf_counter()
    tries: dict[str, list[bool]] = {}
    with Refiner(example.problem) as refiner:
        for i in sampled(example):
            plan = example.plans[i]
            tries[str(i)] = [refiner.refine(plan, seed=SEED + k).success for k in range(seeds)]
    return {"key": example.key, "seeds": seeds, "tries": tries,
            "seconds": round(time.perf_counter() - start, 2)}  # fmt: skip


def interleaved(examples: list[Example]) -> list[Example]:
    """The problems of each dataset in turn, so a partial run covers every set alike."""
    sets = list(_by_dataset(examples).values())
    return [s[k] for k in range(max(map(len, sets), default=0)) for s in sets if k < len(s)]


def read_rows(path: Path, seeds: int) -> dict[str, dict]:
    if not path.exists():
        return {}
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {r["key"]: r for r in rows if r["seeds"] == seeds}


def odds(example: Example, row: dict) -> list[float]:
    """Each sampled plan's odds from its fresh tries, (successes + 1/2) / (tries + 1), so
    one that failed them all still ranks above the plans known infeasible before any draw
    (refused by a precheck, or the irrelevant-object rule's), which score 0."""
    out = [0.0] * len(example.plans)
    for i, tries in row["tries"].items():
        out[int(i)] = (sum(tries) + 0.5) / (len(tries) + 1)
    return out


def fresh_labels(example: Example, row: dict) -> list[int]:
    """The labels with each sampled plan's replaced by the fresh tries' majority."""
    labels = list(example.labels)
    for i, tries in row["tries"].items():
        labels[int(i)] = int(np.mean(tries) > 0.5)
    return labels


def model_scores(path: str, examples: list[Example], crops: dict) -> list[list[float]]:
    """Each example's plans scored by a checkpoint, as validation scores them."""
    from services.scorer.train import _loaded_groups, group_scores

    model, groups, device = _loaded_groups(path, examples, crops)
    return group_scores(model, groups, device)[0]


def metrics(examples: list[Example], scores: list[list[float]], labels: list[list[int]]) -> dict:
    groups = [
        Ranked(
            scores=s,
            labels=y,
            lengths=[len(p) for p in e.plans],
            prechecked=e.prechecked or [False] * len(e.plans),
        )
        for e, s, y in zip(examples, scores, labels, strict=True)
    ]
    flat_s = [v for s in scores for v in s]
    flat_y = [v for y in labels for v in y]
    c = classification(flat_s, flat_y)
    p = planning(groups)
    keep = ("top1", "sampled_top1", "infeasible_before_mean", "sampled_infeasible_before_mean")
    return {
        "problems": len(examples),
        **{k: round(p[k], 3) for k in keep},
        **{k: round(c[k], 3) for k in ("accuracy", "balanced_accuracy", "auroc")},
    }


def summarise(examples: list[Example], rows: dict[str, dict], model: str | None, crops) -> dict:
    done = [e for e in examples if e.key in rows]
    scorers = {"odds": [odds(e, rows[e.key]) for e in done]}
    if model:
        scorers["model"] = model_scores(model, done, crops)
    committed = [list(e.labels) for e in done]
    fresh = [fresh_labels(e, rows[e.key]) for e in done]
    out: dict = {}
    for name, subset in [("all", done), *_by_dataset(done).items()]:
        idx = [done.index(e) for e in subset]
        part = {}
        for scorer, scores in scorers.items():
            part[f"{scorer} vs committed labels"] = metrics(
                subset, [scores[i] for i in idx], [committed[i] for i in idx]
            )
        if model:
            part["model vs fresh labels"] = metrics(
                subset, [scorers["model"][i] for i in idx], [fresh[i] for i in idx]
            )
        part["fresh tries refined"] = _refined_shares(subset, rows)
        out[name] = part
    return out


def _by_dataset(examples: list[Example]) -> dict[str, list[Example]]:
    out: dict[str, list[Example]] = {}
    for e in examples:
        out.setdefault(Path(dataset_of(e.key)).name, []).append(e)
    return out


def _refined_shares(examples: list[Example], rows: dict[str, dict]) -> dict:
    """The share of fresh tries that refined, by the plan's committed label."""
    tries: dict[str, list[bool]] = {"labelled feasible": [], "labelled infeasible": []}
    for e in examples:
        for i, t in rows[e.key]["tries"].items():
            side = "labelled feasible" if e.labels[int(i)] else "labelled infeasible"
            tries[side] += t
    return {
        side: {"plans_tries": len(t), "refined": round(float(np.mean(t)), 3) if t else None}
        for side, t in tries.items()
    }


def figure(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in result["by_set"] if n != "all"] + ["all"]
    measures = [("top1", 0.90), ("accuracy", 0.916), ("auroc", 0.97)]
    fig, axes = plt.subplots(1, len(measures), figsize=(10, 3.2), sharey=True)
    width = 0.38
    x = np.arange(len(names))
    for ax, (measure, target) in zip(axes, measures, strict=True):
        for k, (scorer, colour) in enumerate(
            (("model vs committed labels", "tab:blue"), ("odds vs committed labels", "tab:grey"))
        ):
            values = [result["by_set"][n].get(scorer, {}).get(measure, np.nan) for n in names]
            ax.bar(x + (k - 0.5) * width, values, width, color=colour,
                   label=scorer.replace(" vs committed labels", ""))  # fmt: skip
        ax.axhline(target, color="tab:red", ls="--", lw=1, label="target")
        ax.set_xticks(x, names, fontsize=7)
        ax.set_title(measure)
        ax.set_ylim(0.4, 1.0)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        f"Against one-refinement labels: the model and the plans' odds ({result['seeds']} fresh tries)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", action="append", required=True)
    ap.add_argument("--val-fraction", type=float, default=0.1)
    ap.add_argument("--split-seed", type=int, default=0, help="the shipped model's split: 0")
    ap.add_argument("--seeds", type=int, default=3, help="fresh tries per plan")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--problems", type=int, help="only the first N validation problems")
    ap.add_argument("--model", help="a checkpoint to score the same plans with")
    ap.add_argument("--rows", default="bench/results/label_ceiling.rows.jsonl")
    ap.add_argument("--out", default="bench/results/label_ceiling.json")
    args = ap.parse_args()

    examples, crops = load_examples(args.dataset, 64, progress=False)
    _, val = split_by_problem(examples, args.val_fraction, args.split_seed)
    val = interleaved(val)[: args.problems]
    rows_path = Path(args.rows)
    rows = read_rows(rows_path, args.seeds)
    todo = [e for e in val if e.key not in rows]
    rows_path.parent.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(args.workers) as pool, rows_path.open("a") as journal:
        futures = [pool.submit(refine_again, e, args.seeds) for e in todo]
        for future in tqdm(as_completed(futures), total=len(futures), unit="problem"):
            row = future.result()
            journal.write(json.dumps(row) + "\n")
            journal.flush()
            rows[row["key"]] = row
    result = {
        "bench": "label_ceiling",
        "code": code_version(),
        "datasets": args.dataset,
        "split": {"val_fraction": args.val_fraction, "split_seed": args.split_seed},
        "seeds": args.seeds,
        "model": args.model,
        "refinement_seconds": round(sum(rows[e.key]["seconds"] for e in val if e.key in rows), 1),
        "by_set": summarise(val, rows, args.model, crops),
    }
    emit(result, args.out)
    figure(result, Path(args.out).with_suffix(".png"))


if __name__ == "__main__":
    main()
