"""The paper's ablations (Figure 6): the full model against models trained without object
images, without init literals, or without continuous values, all with the same budget and
the same problem split, compared by validation metrics."""

from __future__ import annotations

from services.evaluation.report import fmt
from services.evaluation.study import Rows, Study, headline, load_data, train_one, trained

# name -> PigiConfig overrides (the `pigi train --no-*` switches)
VARIANTS: dict[str, dict] = {
    "full": {},
    "no-images": {"use_images": False},
    "no-init": {"use_init": False},
    "no-values": {"use_values": False},
}
METRICS = ("top1", "accuracy", "balanced_accuracy", "auroc")  # top-1 first: the planner's metric


def run_ablations(study: Study, variants: list[str] | None = None) -> list[dict]:
    names = variants or list(VARIANTS)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        raise ValueError(
            f"--variants: unknown ablation {unknown[0]!r}; choose from {', '.join(VARIANTS)}"
        )
    rows = Rows(study.out / "ablations.json", study.signature())
    todo = [n for n in names if not rows.done(n)]
    if todo:
        examples, crops = load_data(study)
        for name in todo:
            path, progress = train_one(study, f"ablation-{name}", examples, crops, VARIANTS[name])
            rows.put(
                {
                    "name": name,
                    "model": VARIANTS[name],
                    "val": headline(progress.get("metrics", {})),
                    "val_by_dataset": {
                        ds: headline(m) for ds, m in progress.get("metrics_by_dataset", {}).items()
                    },
                    **trained(path, progress),
                }
            )
    result = rows.ordered(names)
    plot(result, study.out / "ablations.png")
    return result


def plot(rows: list[dict], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 3.8))
    x = np.arange(len(rows))
    width = 0.8 / len(METRICS)
    for i, metric in enumerate(METRICS):
        values = [r["val"].get(metric) or 0.0 for r in rows]
        bars = ax.bar(x + (i - (len(METRICS) - 1) / 2) * width, values, width, label=metric)
        ax.bar_label(bars, fmt="%.2f", fontsize=7, padding=1)
    ax.set_xticks(x, [r["name"] for r in rows])
    ax.set_ylim(0, 1.18)
    ax.set_ylabel("validation")
    ax.set_title("PIGINet ablations (same data, split and training budget)")
    ax.legend(loc="upper center", ncol=len(METRICS), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def table(rows: list[dict]) -> str:
    lines = ["| model | accuracy | balanced accuracy | AUROC | top-1 | epochs | seconds |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        v = r["val"]
        lines.append(
            f"| {r['name']} | {fmt(v['accuracy'], 3)} | {fmt(v['balanced_accuracy'], 3)} | "
            f"{fmt(v['auroc'], 3)} | {fmt(v['top1'], 3)} | {r['epochs_run']} | {r['seconds']:.0f} |"
        )
    return "\n".join(lines)
