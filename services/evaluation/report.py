"""What an evaluation shows: per-planner statistics, the headline cuts, the targets, and
the figures (stacked time bars as the paper's Figure 4a, false positives as Figure 4b)."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from services.evaluation.diagnosis import diagnose, explain

PARTS = ("task_planning_seconds", "scoring_seconds", "refinement_seconds")
PART_NAMES = {"task_planning_seconds": "task planning", "scoring_seconds": "scoring",
              "refinement_seconds": "refinement"}  # fmt: skip
TARGET_CUT = 0.80  # PIGI's cut in mean total time against Baseline
TARGET_ORACLE_RATIO = 1.5  # PIGI's mean within this factor of the Oracle's
TARGET_MEDIAN_FP = 1  # median infeasible plans PIGI refines before success


def _stats(values: list[float]) -> dict:
    if not values:
        return {"mean": None, "median": None, "std": None}
    return {
        "mean": statistics.fmean(values),
        "median": statistics.median(values),
        "std": statistics.stdev(values) if len(values) > 1 else 0.0,
    }


def summarise(rows: list[dict], planners: list[str]) -> dict:
    """Over the problems every planner has a row for, so the comparison is like for like."""
    by_seed: dict[int, dict[str, dict]] = {}
    for r in rows:
        by_seed.setdefault(r["seed"], {})[r["planner"]] = r
    seeds = sorted(s for s, got in by_seed.items() if all(p in got for p in planners))
    out: dict = {"problems": len(seeds), "seeds": seeds, "planners": {}}
    for p in planners:
        mine = [by_seed[s][p] for s in seeds]
        solved = [r for r in mine if r["success"]]
        fps = [r["infeasible_refined"] for r in solved]
        out["planners"][p] = {
            "success_rate": len(solved) / len(mine) if mine else None,
            "valid": sum(r["valid"] is True for r in solved),
            "total_seconds": _stats([r["total_seconds"] for r in mine]),
            **{part: _stats([r[part] for r in mine]) for part in PARTS},
            "infeasible_refined": {**_stats(fps), "max": max(fps) if fps else None},
            "deferred_solutions": sum(
                r["solution_score"] is not None and r["solution_score"] < 0.5 for r in solved
            ),
        }
    out["cuts"] = _cuts(out["planners"])
    out["targets"] = _targets(out)
    out["diagnosis"] = diagnose(by_seed, seeds, planners)
    out["solved_by_all"] = _solved_by_all(by_seed, seeds, planners)
    return out


def _solved_by_all(by_seed: dict, seeds: list[int], planners: list[str]) -> dict:
    """The same statistics over the problems every planner solved: problems no planner can
    solve within the cap add the cap to every mean alike and hide the ordering's effect."""
    common = [s for s in seeds if all(by_seed[s][p]["success"] for p in planners)]
    times = {p: _stats([by_seed[s][p]["total_seconds"] for s in common]) for p in planners}
    return {"problems": len(common), "total_seconds": times,
            "cuts": _cuts({p: {"total_seconds": t} for p, t in times.items()})}  # fmt: skip


def _cut(a: float | None, b: float | None) -> float | None:
    """How much smaller a is than b, as a fraction of b."""
    return None if a is None or not b else 1.0 - a / b


def _cuts(p: dict) -> dict:
    cuts = {}
    if "pigi" in p and "baseline" in p:
        pigi, base = p["pigi"]["total_seconds"], p["baseline"]["total_seconds"]
        cuts["pigi_vs_baseline_mean"] = _cut(pigi["mean"], base["mean"])
        cuts["pigi_vs_baseline_median"] = _cut(pigi["median"], base["median"])
    if "pigi" in p and "oracle" in p:
        pigi, oracle = p["pigi"]["total_seconds"], p["oracle"]["total_seconds"]
        cuts["pigi_over_oracle_mean"] = pigi["mean"] / oracle["mean"] if oracle["mean"] else None
        cuts["pigi_over_oracle_median"] = (
            pigi["median"] / oracle["median"] if oracle["median"] else None
        )
    return cuts


def _targets(summary: dict) -> dict:
    p, cuts = summary["planners"], summary["cuts"]
    targets = {"all_planners_solve_every_problem": all(
        v["success_rate"] == 1.0 for v in p.values())}  # fmt: skip
    if "pigi_vs_baseline_mean" in cuts and cuts["pigi_vs_baseline_mean"] is not None:
        targets["pigi_cuts_mean_by_80_percent"] = cuts["pigi_vs_baseline_mean"] >= TARGET_CUT
    if cuts.get("pigi_over_oracle_mean") is not None:
        targets["pigi_mean_within_1.5x_oracle"] = (
            cuts["pigi_over_oracle_mean"] <= TARGET_ORACLE_RATIO
        )
    if "pigi" in p and p["pigi"]["infeasible_refined"]["median"] is not None:
        targets["pigi_median_false_positives_at_most_1"] = (
            p["pigi"]["infeasible_refined"]["median"] <= TARGET_MEDIAN_FP
        )
    return targets


def fmt(x, digits: int = 2) -> str:
    """A number for a table cell; '-' when there is none."""
    return "-" if x is None else f"{x:.{digits}f}"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def markdown(problem_set: str, summary: dict, command: str) -> str:
    lines = [
        f"# Evaluation: {problem_set}",
        "",
        f"{summary['problems']} held-out problems (test seeds {_seed_range(summary['seeds'])}), "
        "every planner on every problem, interleaved per problem.",
        "",
        f"Reproduce: `{command}`",
        "",
        "| planner | success | mean s | median s | std s | task planning | scoring | "
        "refinement | infeasible refined (median / mean / max) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, p in summary["planners"].items():
        t, fp = p["total_seconds"], p["infeasible_refined"]
        lines.append(
            f"| {name} | {_pct(p['success_rate'])} | {fmt(t['mean'])} | {fmt(t['median'])} | "
            f"{fmt(t['std'])} | {fmt(p['task_planning_seconds']['mean'])} | "
            f"{fmt(p['scoring_seconds']['mean'])} | {fmt(p['refinement_seconds']['mean'])} | "
            f"{fmt(fp['median'], 1)} / {fmt(fp['mean'], 1)} / {fp['max'] if fp['max'] is not None else '-'} |"
        )
    c = summary["cuts"]
    lines += ["", "## Headline", ""]
    if "pigi_vs_baseline_mean" in c:
        lines.append(
            f"- PIGI against Baseline: mean total time cut by {_pct(c['pigi_vs_baseline_mean'])}, "
            f"median by {_pct(c['pigi_vs_baseline_median'])} (paper: 80% and 78%)."
        )
    if "pigi_over_oracle_mean" in c:
        lines.append(
            f"- PIGI against Oracle: mean {fmt(c['pigi_over_oracle_mean'])}x, median "
            f"{fmt(c['pigi_over_oracle_median'])}x the Oracle's."
        )
    both = summary.get("solved_by_all", {})
    if both.get("problems") and "pigi_vs_baseline_mean" in both["cuts"]:
        bc = both["cuts"]
        lines.append(
            f"- On the {both['problems']} problems every planner solved: PIGI's mean cut by "
            f"{_pct(bc['pigi_vs_baseline_mean'])}, median by "
            f"{_pct(bc['pigi_vs_baseline_median'])} against Baseline"
            + (
                f"; {fmt(bc['pigi_over_oracle_mean'])}x the Oracle's mean"
                if bc.get("pigi_over_oracle_mean") is not None
                else ""
            )
            + "."
        )
    if "pigi" in summary["planners"]:
        d = summary["planners"]["pigi"]["deferred_solutions"]
        lines.append(
            f"- PIGI scored the plan that refined below 0.5 (so refined it late) on {d} problems."
        )
    lines += ["", "## Targets", ""]
    for name, met in summary["targets"].items():
        lines.append(f"- {name.replace('_', ' ')}: {'met' if met else 'MISSED'}")
    why = explain(summary)
    if why:
        lines += ["", "## Why (read off the rows)", "", *why]
    lines += [
        "",
        "Figures: [runtime.png](runtime.png), [false_positives.png](false_positives.png).",
    ]
    return "\n".join(lines) + "\n"


def _seed_range(seeds: list[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if seeds else "none"


def figures(problem_set: str, summary: dict, out: Path, per_problem: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = list(summary["planners"])
    p = summary["planners"]
    n = summary["problems"]
    fig, (ax, dots) = plt.subplots(1, 2, figsize=(9, 3.8))
    bottom = [0.0] * len(names)
    for part in PARTS:
        heights = [p[name][part]["mean"] or 0.0 for name in names]
        ax.bar(names, heights, bottom=bottom, label=PART_NAMES[part])
        bottom = [b + h for b, h in zip(bottom, heights, strict=True)]
    # whiskers: the standard error of the mean (a std reaches below zero on these tails)
    sem = [(p[name]["total_seconds"]["std"] or 0.0) / max(n, 1) ** 0.5 for name in names]
    ax.errorbar(names, bottom, yerr=sem, fmt="none", ecolor="black", capsize=4)
    ax.set_ylabel("mean planning time (s), whiskers: s.e.m.")
    ax.set_title(f"time per problem ({n} problems)")
    ax.legend(frameon=False, fontsize=8, loc="upper right")
    # every problem's total, so the tail that drives the means is visible
    seeds = [str(seed) for seed in summary["seeds"]]
    jitter = np.random.default_rng(0).uniform(-0.15, 0.15, len(seeds))
    for i, name in enumerate(names):
        totals = [per_problem[seed][name]["total_seconds"] for seed in seeds]
        solved = [per_problem[seed][name]["success"] for seed in seeds]
        colours = ["tab:blue" if ok else "tab:red" for ok in solved]
        dots.scatter(i + jitter, totals, s=12, c=colours, alpha=0.7)
        if totals:
            dots.hlines(np.median(totals), i - 0.3, i + 0.3, colors="black")
    dots.set_xticks(range(len(names)), names)
    dots.set_yscale("log")
    dots.set_ylabel("total seconds per problem (log)")
    dots.set_title("each problem (red: unsolved; bar: median)")
    fig.suptitle(problem_set)
    fig.tight_layout()
    fig.savefig(out / "runtime.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    counts = [
        [per_problem[seed][name]["infeasible_refined"] for seed in seeds
         if per_problem[seed][name]["success"]]
        for name in names
    ]  # fmt: skip
    ax.boxplot(counts, showmeans=True, meanprops={"marker": "D", "markerfacecolor": "tab:red"})
    ax.set_xticks(range(1, len(names) + 1), names)
    ax.set_ylabel("infeasible plans refined before success")
    ax.set_title(f"{problem_set}: false positives", fontsize=11)
    ax.set_xlabel("solved problems; box: quartiles and median, diamond: mean", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "false_positives.png", dpi=120)
    plt.close(fig)


def write(
    problem_set: str,
    rows: list[dict],
    planners: list[str],
    out: Path,
    command: str,
    code: str | None = None,
) -> dict:
    """results.json, summary.md and the figures; `code` is the version the rows were run by."""
    summary = summarise(rows, planners)
    per_problem: dict[str, dict] = {}
    for r in sorted(rows, key=lambda r: (r["seed"], r["planner"])):
        per_problem.setdefault(str(r["seed"]), {})[r["planner"]] = r
    results = {
        "problem_set": problem_set,
        "code": code,  # the version that wrote this summary
        # the versions that planned the rows (rows from before this field: not known)
        "rows_code": sorted({r.get("code", "unknown") for r in rows}),
        "command": command,
        "summary": summary,
        "problems": per_problem,
    }
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    (out / "summary.md").write_text(markdown(problem_set, summary, command))
    if summary["problems"]:
        figures(problem_set, summary, out, per_problem)
    return summary
