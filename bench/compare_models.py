"""Two PIGI models (or two versions of any planner) on the same problems: paired, per
problem, from two evaluation directories (`pigi evaluate --planners pigi` with each
`--model`, or one code version each, on the same machine at the same time, so their
absolute times compare; rows from another day do not). `--planner` picks whose rows.

Prints JSON (means, medians, per-problem wins, infeasible plans refined) and draws a paired
scatter of total seconds per problem.

Planning is deterministic given a model and the refinement draws: the same model plans the
same attempts on every run, and only their seconds move with the machine's load (two runs
of one model on one draw: the same plans on 50 of 50 problems each set, and 6-12% apart in
mean seconds). So the JSON says on how many problems the two decided alike
(`same_decisions`: the same solution after as many refinements) and compares the rest on
their own (`differing`): there a difference in seconds is the models', not the machine's.
The failing plans sampled (`infeasible_sampled`) and the solution's actions are counts, free
of timing noise.

    python bench/compare_models.py --a build/eval/shipped --b build/eval/c2 \\
        --label-a shipped --label-b rank-sampled --out docs/results/model_pair.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_output import emit

from services.planner.dataset.generate import code_version
from shared.schemas import TaskPlan

SETS = ("table-to-fridge", "fridge-to-fridge")
FIELDS = (
    "total_seconds",
    "refinement_seconds",
    "scoring_seconds",
    "wasted_seconds",
    "infeasible_sampled",
)


def actions(row: dict) -> int | None:
    """The solution's actions (None unsolved)."""
    return len(TaskPlan.parse(row["plan"])) if row.get("plan") else None


def decided_alike(a: dict, b: dict) -> bool:
    """Whether two rows of one problem planned the same attempts: the same solution after
    as many refinements (planning is deterministic given the scores and the draws)."""
    return a.get("plan") == b.get("plan") and a["plans_refined"] == b["plans_refined"]


def planner_rows(directory: Path, problem_set: str, planner: str = "pigi") -> dict[int, dict]:
    path = directory / problem_set / "results.jsonl"
    if not path.exists():
        return {}
    rows = (json.loads(line) for line in path.read_text().splitlines() if line.strip())
    return {r["seed"]: r for r in rows if r["planner"] == planner}


def compare(a: dict[int, dict], b: dict[int, dict]) -> dict:
    seeds = sorted(set(a) & set(b))
    out: dict = {"problems": len(seeds), "seeds": [seeds[0], seeds[-1]] if seeds else []}
    if not seeds:
        return out
    for field in FIELDS:
        for tag, rows in (("a", a), ("b", b)):
            # an unsolved problem has no count of plans before its (missing) solution
            values = [float(rows[s][field]) for s in seeds if rows[s][field] is not None]
            out[f"{tag}_{field}_mean"] = statistics.mean(values) if values else None
            out[f"{tag}_{field}_median"] = statistics.median(values) if values else None
    # the code versions that planned the rows (each row records its own)
    out["rows_code"] = {t: sorted({r[s]["code"] for s in seeds}) for t, r in (("a", a), ("b", b))}
    out["b_faster"] = sum(b[s]["total_seconds"] < a[s]["total_seconds"] for s in seeds)
    for tag, rows in (("a", a), ("b", b)):
        lengths = [n for n in (actions(rows[s]) for s in seeds) if n is not None]
        out[f"{tag}_solution_actions_mean"] = statistics.mean(lengths) if lengths else None
    differing = [s for s in seeds if not decided_alike(a[s], b[s])]
    out["same_decisions"] = len(seeds) - len(differing)
    out["differing"] = {"problems": len(differing), "seeds": differing}
    for tag, rows in (("a", a), ("b", b)):
        for field in ("total_seconds", "wasted_seconds", "infeasible_sampled"):
            values = [float(rows[s][field] or 0) for s in differing]
            out["differing"][f"{tag}_{field}_sum"] = sum(values)
    out["differing"]["b_faster"] = sum(
        b[s]["total_seconds"] < a[s]["total_seconds"] for s in differing
    )
    out["success"] = {t: sum(bool(r[s]["success"]) for s in seeds) for t, r in (("a", a), ("b", b))}
    out["valid"] = {t: sum(bool(r[s]["valid"]) for s in seeds) for t, r in (("a", a), ("b", b))}
    return out


def draw(pairs: dict[str, tuple[dict, dict]], labels: tuple[str, str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = {name: ab for name, ab in pairs.items() if set(ab[0]) & set(ab[1])}
    if not pairs:  # no set with rows in both: nothing to draw
        return
    fig, axes = plt.subplots(1, len(pairs), figsize=(5 * len(pairs), 4.6), squeeze=False)
    for ax, (name, (a, b)) in zip(axes[0], pairs.items(), strict=True):
        seeds = sorted(set(a) & set(b))
        xs = [a[s]["total_seconds"] for s in seeds]
        ys = [b[s]["total_seconds"] for s in seeds]
        top = max(xs + ys) * 1.2
        ax.plot([0.1, top], [0.1, top], color="grey", lw=1, ls="--")
        ax.scatter(xs, ys, s=18, alpha=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"{labels[0]}: total s")
        ax.set_ylabel(f"{labels[1]}: total s")
        ax.set_title(
            f"{name}, {len(seeds)} problems\nbelow the line: {labels[1]} faster", fontsize=10
        )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--a", required=True, type=Path, help="evaluation dir of model a")
    parser.add_argument("--b", required=True, type=Path, help="evaluation dir of model b")
    parser.add_argument("--label-a", default="a")
    parser.add_argument("--label-b", default="b")
    parser.add_argument("--out", help="JSON to write; the figure goes beside it (.png)")
    parser.add_argument(
        "--planner", default="pigi", help="whose rows to pair (default pigi; any planner)"
    )
    args = parser.parse_args(argv)
    pairs = {s: tuple(planner_rows(d, s, args.planner) for d in (args.a, args.b)) for s in SETS}
    result = {
        "bench": "compare_models",
        "code": code_version(),
        "a": {"label": args.label_a, "dir": str(args.a)},
        "b": {"label": args.label_b, "dir": str(args.b)},
        "planner": args.planner,
        "sets": {s: compare(a, b) for s, (a, b) in pairs.items()},
    }
    emit(result, args.out)
    if args.out:
        draw(pairs, (args.label_a, args.label_b), Path(args.out).with_suffix(".png"))


if __name__ == "__main__":
    main()
