"""Leave-one-asset-out (the paper's Figure 5a): for each chosen food or fridge asset, train
without the problems whose goal involves it, then compare the model's accuracy on unseen
problems with seen assets (its validation split) against the held-out asset's problems."""

from __future__ import annotations

from collections import Counter

from services.evaluation.report import fmt
from services.evaluation.study import Rows, Study, headline, load_data, train_one, trained
from services.scorer.data import Example
from shared.schemas import Problem
from shared.schemas.scene import Category

KINDS = (Category.FOOD, Category.FRIDGE)


def goal_assets(problem: Problem) -> set[str]:
    """Asset ids of the bodies the goal names: its objects, and the bodies of its regions."""
    regions = {r.name: r.body for r in problem.scene.regions}
    bodies = {b.name: b for b in problem.scene.bodies}
    names = set()
    for literal in problem.goal:
        obj, region = literal.args
        names |= {obj, regions[region]}
    return {bodies[n].asset.id for n in names}


def asset_kinds(examples: list[Example]) -> dict[str, Category]:
    return {b.asset.id: b.category for e in examples for b in e.problem.scene.bodies}


def most_common(examples: list[Example], per_kind: int = 3) -> list[str]:
    """The `per_kind` food and fridge assets that most goals involve (ties by id)."""
    kinds = asset_kinds(examples)
    counts = Counter(a for e in examples for a in goal_assets(e.problem))
    chosen = []
    for kind in KINDS:
        ranked = sorted((a for a in counts if kinds[a] == kind), key=lambda a: (-counts[a], a))
        chosen += ranked[:per_kind]
    return chosen


def run_generalisation(study: Study, assets: list[str] | None = None) -> list[dict]:
    from services.scorer.train import evaluate_checkpoint

    rows = Rows(study.out / "generalisation.json", study.signature())
    examples, crops, kinds = [], {}, {}
    if assets is None or not all(rows.done(a) for a in assets):
        examples, crops = load_data(study)
        kinds = asset_kinds(examples)
        assets = assets or most_common(examples)
        unknown = [a for a in assets if kinds.get(a) not in KINDS]
        if unknown:
            raise ValueError(
                f"--assets: {unknown[0]!r} is not a food or fridge asset of these datasets"
            )
    for asset in assets:
        if rows.done(asset):
            continue
        held = [e for e in examples if asset in goal_assets(e.problem)]
        seen = [e for e in examples if asset not in goal_assets(e.problem)]
        if not held:
            raise ValueError(f"--assets: no problem's goal involves {asset!r}")
        path, progress = train_one(study, f"loao-{asset}", seen, crops)
        rows.put(
            {
                "name": asset,
                "kind": str(kinds[asset]),
                "seen": headline(progress.get("metrics", {})),
                "held_out": headline(evaluate_checkpoint(path, held, crops)),
                "train_problems": progress.get("train", {}).get("problems"),
                "held_out_problems": len(held),
                **trained(path, progress),
            }
        )
    result = rows.ordered(assets)
    plot(result, study.out / "generalisation.png")
    return result


def plot(rows: list[dict], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2))
    colours = {"food": "tab:orange", "fridge": "tab:blue"}
    for ax, metric in zip(axes, ("accuracy", "balanced_accuracy"), strict=True):
        for kind, colour in colours.items():
            mine = [r for r in rows if r["kind"] == kind]
            xs = [r["seen"][metric] for r in mine]
            ys = [r["held_out"][metric] for r in mine]
            ax.scatter(xs, ys, c=colour, label=f"{kind} asset held out", s=40)
            for r, x, y in zip(mine, xs, ys, strict=True):
                ax.annotate(r["name"], (x, y), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")  # fmt: skip
        values = [v for r in rows for v in (r["seen"][metric], r["held_out"][metric]) if v]
        low = max(0.0, min(values, default=0.5) - 0.05)
        ax.plot([low, 1], [low, 1], "k--", lw=0.8, label="held out = seen")
        ax.set_xlim(low, 1.0)
        ax.set_ylim(low, 1.0)
        ax.set_xlabel(f"{metric.replace('_', ' ')}, seen assets (validation)")
        ax.set_ylabel(f"{metric.replace('_', ' ')}, held-out asset")
        ax.set_aspect("equal")
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Leave-one-asset-out: PIGINet on problems with an asset it never saw")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def table(rows: list[dict]) -> str:
    lines = ["| held-out asset | kind | held-out problems | accuracy seen / held out | "
             "balanced accuracy seen / held out | AUROC seen / held out |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        s, h = r["seen"], r["held_out"]
        cells = [
            f"{fmt(s[m], 3)} / {fmt(h[m], 3)}" for m in ("accuracy", "balanced_accuracy", "auroc")
        ]
        lines.append(f"| {r['name']} | {r['kind']} | {r['held_out_problems']} | " +
                     " | ".join(cells) + " |")  # fmt: skip
    return "\n".join(lines)
