"""What an evaluation shows: per-planner statistics, the headline cuts in the paper's terms
(against its baseline, `baseline-paper`) and ours (against `baseline`, with the opening
check), the targets, and the figures (stacked time bars as the paper's Figure 4a, false
positives as Figure 4b)."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from services.evaluation import measures
from services.evaluation.diagnosis import BASELINES, diagnose, explain, set_aside
from services.evaluation.draws import row_draws
from services.evaluation.intervals import LEVEL, target_intervals

PARTS = ("task_planning_seconds", "scoring_seconds", "refinement_seconds")
PART_NAMES = {"task_planning_seconds": "task planning", "scoring_seconds": "scoring",
              "refinement_seconds": "refinement"}  # fmt: skip
PART_HATCHES = {"task_planning_seconds": "//", "scoring_seconds": "..", "refinement_seconds": ""}
# one colour per planner, the same in every figure and problem set
COLOURS = {"baseline-paper": "tab:gray", "baseline": "tab:blue", "pigi": "tab:orange",
           "oracle": "tab:green"}  # fmt: skip
TARGET_ORACLE_RATIO = 1.2  # PIGI's mean at most this factor of the Oracle's
TARGET_CUT_VS_PAPER = 0.80  # PIGI's cut in mean total time against baseline-paper
# The paper's published mean seconds per problem set, (its Baseline, PIGI, Oracle), from the
# authors' plotting data (the reference notes): the headline sets each set's cut and ratio
# beside the paper's own. Its Baseline is our `baseline-paper`.
PAPER_MEANS: dict[str, tuple[float, float, float]] = {
    "table-to-fridge": (42, 8, 12),
    "fridge-to-fridge": (168, 37, 27),
    "counter-to-storage": (195, 83, 41),
    "counter-to-pot": (80, 50, 41),
    "pot-to-storage": (217, 143, 118),
    "counter-to-sink": (47, 28, 27),
    "sink-to-storage": (177, 167, 110),
    "fridge-to-fridge-stapler": (191, 35, 19),
}
TARGET_SAVING_SHARE = 0.70  # share of the Oracle's possible saving against baseline
TARGET_MEDIAN_FP = 1  # median infeasible plans PIGI refines before success


def _stats(values: list[float]) -> dict:
    if not values:
        return {"mean": None, "median": None, "std": None}
    return {
        "mean": statistics.fmean(values),
        "median": statistics.median(values),
        "std": statistics.stdev(values) if len(values) > 1 else 0.0,
    }


def _validity(solved: list[dict]) -> dict:
    """The validator's verdict on every solution: True, a violation, or none recorded."""
    valid = sum(r.get("valid") is True for r in solved)
    unchecked = sum(r.get("valid") is None for r in solved)
    return {"valid": valid, "invalid": len(solved) - valid - unchecked, "unchecked": unchecked}


def summarise(rows: list[dict], planners: list[str]) -> dict:
    """Over the problems every planner has a row for, so the comparison is like for like."""
    by_seed: dict[int, dict[str, dict]] = {}
    for r in rows:
        by_seed.setdefault(r["seed"], {})[r["planner"]] = r
    seeds = sorted(s for s, got in by_seed.items() if all(p in got for p in planners))
    out: dict = {"problems": len(seeds), "seeds": seeds, "planners": {}}
    draws = [row_draws(by_seed[s][p]) for s in seeds for p in planners]
    out["refine_seeds"] = sorted({d["refine_seed"] for d in draws})
    out["labels_given"] = any(d["labels_given"] for d in draws)
    for p in planners:
        mine = [by_seed[s][p] for s in seeds]
        solved = [r for r in mine if r["success"]]
        fps = [r["infeasible_refined"] for r in solved]
        out["planners"][p] = {
            "solved": len(solved),
            "success_rate": len(solved) / len(mine) if mine else None,
            "validity": _validity(solved),
            "total_seconds": _stats([r["total_seconds"] for r in mine]),
            **{part: _stats([r[part] for r in mine]) for part in PARTS},
            "infeasible_refined": {**_stats(fps), "max": max(fps) if fps else None},
            "infeasible_sampled": _stats(
                [r["infeasible_sampled"] for r in solved if r.get("infeasible_sampled") is not None]
            ),
            "deferred_solutions": sum(set_aside(r) for r in solved),
        }
    out["cuts"] = _cuts(out["planners"])
    out["targets"] = _targets(out)
    for name, bounds in target_intervals(by_seed, seeds, planners).items():
        out["targets"][name]["interval"] = bounds  # `LEVEL` of resampled problem sets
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


def _slug(planner: str) -> str:
    return planner.replace("-", "_")


def _cut(a: float | None, b: float | None) -> float | None:
    """`measures.cut`; none without both, or against nothing."""
    return None if a is None or not b else measures.cut(a, b)


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or not b else measures.ratio(a, b)


def _saving_share(b: float | None, p: float | None, o: float | None) -> float | None:
    """`measures.saving_share`; none when the Oracle saves nothing (B == O)."""
    if b is None or p is None or o is None or b == o:
        return None
    return measures.saving_share(b, p, o)


def _cuts(p: dict) -> dict:
    """Each metric only when every planner it needs was evaluated."""
    cuts: dict = {}
    if "pigi" not in p:
        return cuts
    pigi = p["pigi"]["total_seconds"]
    oracle = p["oracle"]["total_seconds"] if "oracle" in p else None
    for name in BASELINES:
        if name not in p:
            continue
        base = p[name]["total_seconds"]
        cuts[f"pigi_vs_{_slug(name)}_mean"] = _cut(pigi["mean"], base["mean"])
        cuts[f"pigi_vs_{_slug(name)}_median"] = _cut(pigi["median"], base["median"])
        if oracle is not None:
            cuts[f"pigi_share_of_oracle_saving_vs_{_slug(name)}"] = _saving_share(
                base["mean"], pigi["mean"], oracle["mean"]
            )
            # what a perfect order reaches at the same refinement costs: a cut's ceiling
            cuts[f"oracle_vs_{_slug(name)}_mean"] = _cut(oracle["mean"], base["mean"])
    if oracle is not None:
        cuts["pigi_over_oracle_mean"] = _ratio(pigi["mean"], oracle["mean"])
        cuts["pigi_over_oracle_median"] = _ratio(pigi["median"], oracle["median"])
    return cuts


def _judge(
    value: float | None, *, at_most: float | None = None, at_least: float | None = None
) -> dict:
    """A target as a value: met (none when there is nothing to judge), the value, the bound."""
    if at_most is not None:
        met = None if value is None else value <= at_most
        return {"met": met, "value": value, "at_most": at_most}
    met = None if value is None else value >= at_least
    return {"met": met, "value": value, "at_least": at_least}


def _targets(summary: dict) -> dict:
    """The targets whose planners were evaluated, each met, missed, or not judged (null)."""
    p, cuts = summary["planners"], summary["cuts"]
    targets = {}
    if "pigi_over_oracle_mean" in cuts:
        targets["pigi_mean_within_1.2x_oracle"] = _judge(
            cuts["pigi_over_oracle_mean"], at_most=TARGET_ORACLE_RATIO
        )
    if "pigi_vs_baseline_paper_mean" in cuts:
        targets["pigi_cuts_mean_vs_baseline_paper_by_80_percent"] = _judge(
            cuts["pigi_vs_baseline_paper_mean"], at_least=TARGET_CUT_VS_PAPER
        )
    if "pigi_share_of_oracle_saving_vs_baseline" in cuts:
        targets["pigi_achieves_70_percent_of_oracle_saving_vs_baseline"] = _judge(
            cuts["pigi_share_of_oracle_saving_vs_baseline"], at_least=TARGET_SAVING_SHARE
        )
    if "pigi" in p:
        targets["pigi_median_infeasible_refined_at_most_1"] = _judge(
            p["pigi"]["infeasible_refined"]["median"], at_most=TARGET_MEDIAN_FP
        )
    solutions = sum(v["solved"] for v in p.values())
    faulty = sum(v["validity"]["invalid"] + v["validity"]["unchecked"] for v in p.values())
    targets["every_solution_valid"] = {
        **_judge(faulty if solutions else None, at_most=0),
        "solutions": solutions,
    }
    return targets


TARGET_TEXT = {
    "pigi_mean_within_1.2x_oracle": "PIGI's mean at most 1.2x the Oracle's",
    "pigi_cuts_mean_vs_baseline_paper_by_80_percent": "PIGI's mean cut against "
    "baseline-paper at least 80%",
    "pigi_achieves_70_percent_of_oracle_saving_vs_baseline": "PIGI achieves at least 70% of "
    "the Oracle's possible saving against baseline",
    "pigi_median_infeasible_refined_at_most_1": "median infeasible plans refined by PIGI at most 1",
    "every_solution_valid": "every solution valid (replayed by the validator)",
}


def fmt(x, digits: int = 2) -> str:
    """A number for a table cell; '-' when there is none."""
    return "-" if x is None else f"{x:.{digits}f}"


def _pct(x, digits: int = 0) -> str:
    return "-" if x is None else f"{100 * x:.{digits}f}%"


def _times(x, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}x"


def _against(value: float, bound: float, show, digits: int) -> str:
    """`value` as `show` writes it, with more digits where fewer would print the bound
    itself (79.6% missing an 80% target is written 79.6%, not 80%)."""
    while value != bound and show(value, digits) == show(bound, digits) and digits < 4:
        digits += 1
    return show(value, digits)


def _target_value(name: str, target: dict) -> str:
    v = target["value"]
    if name == "every_solution_valid":
        return "no solutions" if v is None else f"{v} of {target['solutions']} not valid"
    if v is None:
        return "-"
    return _against(v, _bound(target), *_shown(name))


def _interval(name: str, target: dict) -> str:
    """Where the target's value falls on resampled problem sets (`intervals.py`), if known."""
    if not target.get("interval"):
        return ""
    low, high = (_against(x, _bound(target), *_shown(name)) for x in target["interval"])
    return f" ({100 * LEVEL:.0f}% of resampled problem sets: {low} to {high})"


def _bound(target: dict) -> float:
    return target.get("at_most", target.get("at_least"))


def _shown(name: str) -> tuple:
    """How a target's values are written, and with how many digits."""
    if name.startswith("pigi_mean_within"):
        return _times, 2
    if name.startswith("pigi_median"):
        return fmt, 1
    return _pct, 0


def _verdict(met: bool | None) -> str:
    return {True: "met", False: "MISSED", None: "not judged"}[met]


def markdown(problem_set: str, summary: dict, command: str) -> str:
    lines = [
        f"# Evaluation: {problem_set}",
        "",
        f"{summary['problems']} held-out problems (test seeds {_seed_range(summary['seeds'])}), "
        "every planner on every problem, interleaved per problem. `baseline-paper` is the "
        "paper's baseline (length order, sampling only); `baseline` is ours (length order "
        "with the opening check).",
        "",
        *_draws(summary.get("refine_seeds", [0]), summary.get("labels_given", False)),
        f"Reproduce: `{command}`",
        "",
        "| planner | success | valid / invalid / unchecked | mean s | median s | std s | "
        "task planning | scoring | refinement | infeasible refined (median / mean / max) | "
        "of them sampled (median / mean) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, p in summary["planners"].items():
        t, fp, v = p["total_seconds"], p["infeasible_refined"], p["validity"]
        sampled = p.get("infeasible_sampled") or {}
        lines.append(
            f"| {name} | {_pct(p['success_rate'])} ({p['solved']}) | "
            f"{v['valid']} / {v['invalid']} / {v['unchecked']} | {fmt(t['mean'])} | "
            f"{fmt(t['median'])} | {fmt(t['std'])} | "
            f"{fmt(p['task_planning_seconds']['mean'])} | "
            f"{fmt(p['scoring_seconds']['mean'])} | {fmt(p['refinement_seconds']['mean'])} | "
            f"{fmt(fp['median'], 1)} / {fmt(fp['mean'], 1)} / {fp['max'] if fp['max'] is not None else '-'} | "
            f"{fmt(sampled.get('median'), 1)} / {fmt(sampled.get('mean'), 1)} |"
        )
    headline = _headline(summary["cuts"], PAPER_MEANS.get(problem_set))
    if "pigi" in summary["planners"]:
        d = summary["planners"]["pigi"]["deferred_solutions"]
        headline.append(
            f"- The plan that refined was one PIGI had set aside (refined after every plan "
            f"over its batch's floor) on {d} problems."
        )
    if headline:  # none without PIGI: every headline compares PIGI
        lines += ["", "## Headline", "", *headline]
    lines += _solved_by_all_section(summary.get("solved_by_all", {}))
    lines += ["", "## Targets", ""]
    for name, target in summary["targets"].items():
        lines.append(
            f"- {TARGET_TEXT.get(name, name.replace('_', ' '))}: "
            f"{_target_value(name, target)}: {_verdict(target['met'])}{_interval(name, target)}"
        )
    why = explain(summary)
    if why:
        lines += ["", "## Why (read off the rows)", "", *why]
    lines += [
        "",
        "Figures: [runtime.png](runtime.png), [false_positives.png](false_positives.png).",
    ]
    return "\n".join(lines) + "\n"


def _draws(seeds: list[int], given: bool) -> list[str]:
    """Where the draws and the Oracle's labels came from, when not the default's."""
    words = []
    if seeds not in ([], [0]):
        words.append(f"Refinement draws from seed {', '.join(map(str, seeds))}.")
    if given:
        words.append(
            "The Oracle refines by another run's labels (`--oracle-labels`)"
            + (": it knows which plans refined there, not how these draws fall." if words else ".")
        )
    return [" ".join(words), ""] if words else []


def _headline(c: dict, paper: tuple[float, float, float] | None = None) -> list[str]:
    """The headline's lines; with `paper` (`PAPER_MEANS`' entry for the set), the paper's
    cut of the means and its PIGI / Oracle beside ours."""
    lines = []
    names = {"baseline-paper": "the paper's baseline (baseline-paper)",
             "baseline": "our baseline (baseline, with the opening check)"}  # fmt: skip
    for name in BASELINES:
        key = _slug(name)
        if f"pigi_vs_{key}_mean" not in c:
            continue
        theirs = ""
        if paper is not None and name == "baseline-paper":
            theirs = f" (paper: {_pct(measures.cut(paper[1], paper[0]))} on the means)"
        lines.append(
            f"- PIGI against {names[name]}: mean total time cut by "
            f"{_pct(c[f'pigi_vs_{key}_mean'])}, median by {_pct(c[f'pigi_vs_{key}_median'])}"
            f"{theirs}."
        )
    if "pigi_over_oracle_mean" in c:
        theirs = "" if paper is None else f" (paper: {_times(measures.ratio(paper[1], paper[2]))})"
        lines.append(
            f"- PIGI against Oracle: mean {_times(c['pigi_over_oracle_mean'])}, median "
            f"{_times(c['pigi_over_oracle_median'])} the Oracle's{theirs}."
        )
    shares = [
        f"{_pct(c[f'pigi_share_of_oracle_saving_vs_{_slug(name)}'])} against {name}"
        for name in BASELINES
        if f"pigi_share_of_oracle_saving_vs_{_slug(name)}" in c
    ]
    if shares:
        lines.append(
            "- Share of the Oracle's possible saving that PIGI achieves ((B - P) / (B - O) on "
            "means; '-' where the Oracle saves nothing): " + ", ".join(shares) + "."
        )
    return lines


def _solved_by_all_section(both: dict) -> list[str]:
    if not both.get("problems"):
        return []
    lines = [
        "",
        f"## On the {both['problems']} problems every planner solved",
        "",
        "| planner | mean s | median s |",
        "| --- | --- | --- |",
    ]
    for name, t in both["total_seconds"].items():
        lines.append(f"| {name} | {fmt(t['mean'])} | {fmt(t['median'])} |")
    headline = _headline(both["cuts"])
    return lines + (["", *headline] if headline else [])


def _seed_range(seeds: list[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if seeds else "none"


def _colour(planner: str) -> str:
    return COLOURS.get(planner, "tab:purple")


def figures(problem_set: str, summary: dict, out: Path, per_problem: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    names = list(summary["planners"])
    colours = [_colour(name) for name in names]
    planner_handles = [Patch(facecolor=c, label=n) for n, c in zip(names, colours, strict=True)]
    p = summary["planners"]
    n = summary["problems"]
    fig, (ax, dots) = plt.subplots(1, 2, figsize=(10, 4.2))
    bottom = [0.0] * len(names)
    for part in PARTS:
        heights = [p[name][part]["mean"] or 0.0 for name in names]
        ax.bar(names, heights, bottom=bottom, color=colours, edgecolor="black",
               linewidth=0.5, hatch=PART_HATCHES[part])  # fmt: skip
        bottom = [b + h for b, h in zip(bottom, heights, strict=True)]
    # whiskers: the standard error of the mean (a std reaches below zero on these tails)
    sem = [(p[name]["total_seconds"]["std"] or 0.0) / max(n, 1) ** 0.5 for name in names]
    ax.errorbar(names, bottom, yerr=sem, fmt="none", ecolor="black", capsize=4)
    ax.set_ylabel("mean planning time (s), whiskers: s.e.m.")
    ax.set_title(f"time per problem ({n} problems)")
    part_handles = [
        Patch(
            facecolor="white", edgecolor="black", hatch=PART_HATCHES[part], label=PART_NAMES[part]
        )
        for part in PARTS
    ]
    ax.legend(handles=planner_handles + part_handles, frameon=False, fontsize=7, loc="upper right")
    ax.tick_params(axis="x", labelsize=8)
    # every problem's total, so the tail that drives the means is visible
    seeds = [str(seed) for seed in summary["seeds"]]
    jitter = np.random.default_rng(0).uniform(-0.15, 0.15, len(seeds))
    for i, name in enumerate(names):
        totals = np.array([per_problem[seed][name]["total_seconds"] for seed in seeds])
        solved = np.array([bool(per_problem[seed][name]["success"]) for seed in seeds], bool)
        x = i + jitter
        dots.scatter(x[solved], totals[solved], s=12, color=colours[i], alpha=0.7)
        dots.scatter(x[~solved], totals[~solved], s=18, color="black", marker="x")
        if len(totals):
            dots.hlines(np.median(totals), i - 0.3, i + 0.3, colors="black")
    dots.set_xticks(range(len(names)), names, fontsize=8)
    dots.set_yscale("log")
    dots.set_ylabel("total seconds per problem (log)")
    dots.set_title("each problem (bar: median)")
    unsolved = Line2D([], [], color="black", marker="x", linestyle="none", label="unsolved")
    dots.legend(handles=[*planner_handles, unsolved], frameon=False, fontsize=7)
    fig.suptitle(problem_set)
    fig.tight_layout()
    fig.savefig(out / "runtime.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    counts = [
        [per_problem[seed][name]["infeasible_refined"] for seed in seeds
         if per_problem[seed][name]["success"]]
        for name in names
    ]  # fmt: skip
    boxes = ax.boxplot(
        counts,
        patch_artist=True,
        showmeans=True,
        medianprops={"color": "black"},
        meanprops={"marker": "D", "markerfacecolor": "white", "markeredgecolor": "black"},
    )
    for box, colour in zip(boxes["boxes"], colours, strict=True):
        box.set_facecolor(colour)
        box.set_alpha(0.8)
    ax.set_xticks(range(1, len(names) + 1), names, fontsize=8)
    ax.set_ylabel("infeasible plans refined before success")
    ax.set_title(f"{problem_set}: false positives", fontsize=11)
    ax.set_xlabel("solved problems; box: quartiles and median, diamond: mean", fontsize=8)
    ax.legend(handles=planner_handles, frameon=False, fontsize=7, loc="upper right")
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
