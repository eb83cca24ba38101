"""Why an evaluation misses a target, read off its rows: which problems went unsolved and
how, which solutions the validator refused, where each planner's time went, what PIGI's
misses cost against each baseline, and where PIGI's seconds over the Oracle's go.

`diagnose` returns facts (for results.json); `explain` turns them into the sentences of
summary.md, each naming the cause (budget, refinement, model) and what would close it.
"""

from __future__ import annotations

from shared.schemas.outcome import AttemptPass

THRESHOLD = 0.5  # the batch-sorted planner's cut (rows before `solution_tried_in`)
BASELINES = ("baseline-paper", "baseline")  # the length orders PIGI is measured against


def diagnose(by_seed: dict[int, dict[str, dict]], seeds: list[int], planners: list[str]) -> dict:
    out: dict = {"unsolved": [], "not_valid": [], "wasted_share": {}}
    for seed in seeds:
        for p in planners:
            r = by_seed[seed][p]
            if not r["success"]:
                out["unsolved"].append(
                    {
                        "seed": seed,
                        "planner": p,
                        "plans_refined": r.get("plans_refined"),
                        "total_seconds": round(r["total_seconds"], 1),
                    }
                )
            elif r.get("valid") is not True:
                # the violation, or none: the row carries no verdict (nothing replayed it)
                out["not_valid"].append({"seed": seed, "planner": p, "violation": r.get("valid")})
    for p in planners:
        rows = [by_seed[s][p] for s in seeds]
        refinement = sum(r["refinement_seconds"] for r in rows)
        wasted = sum(r.get("wasted_seconds", 0.0) for r in rows)
        out["wasted_share"][p] = wasted / refinement if refinement else None
    if "pigi" in planners:
        out["pigi"] = _pigi(by_seed, seeds, planners)
        if "oracle" in planners:
            out["pigi"]["over_oracle"] = over_oracle(by_seed, seeds)
    return out


_PART_TEXT = {
    "failing_plans": "refining plans that failed",
    "solution_refinement": "refining the solution",
    "task_planning": "task planning (PIGI renders its crops beside K*)",
    "scoring": "scoring",
    "rest": "the rest (validation, setup)",
}


def _parts(row: dict) -> dict[str, float]:
    """A row's total seconds by where they went (the keys of `_PART_TEXT`, in its order);
    the rest (validation, setup) is the total less the others."""
    wasted = row.get("wasted_seconds") or 0.0
    parts = {
        "failing_plans": wasted,
        "solution_refinement": row["refinement_seconds"] - wasted,
        "task_planning": row["task_planning_seconds"],
        "scoring": row["scoring_seconds"],
    }
    parts["rest"] = row["total_seconds"] - sum(parts.values())
    return parts


def over_oracle(by_seed: dict[int, dict[str, dict]], seeds: list[int]) -> dict:
    """PIGI's mean seconds over the Oracle's, per problem, split by where they go: refining
    plans that failed (`wasted_seconds`), refining the solution, task planning (PIGI's
    crops are rendered beside K*), scoring, and the rest; with the problem that adds most
    to the gap, and PIGI's ratio to the Oracle had its failing plans cost what the
    Oracle's did (the Oracle refines failing plans too, where its labels know no feasible
    plan among the first candidates)."""
    n = len(seeds) or 1
    gap = dict.fromkeys(_PART_TEXT, 0.0)
    by_problem = {}
    for seed in seeds:
        pigi, oracle = by_seed[seed]["pigi"], by_seed[seed]["oracle"]
        mine, its = _parts(pigi), _parts(oracle)
        for part in gap:
            gap[part] += (mine[part] - its[part]) / n
        by_problem[seed] = pigi["total_seconds"] - oracle["total_seconds"]
    pigi_mean = sum(by_seed[s]["pigi"]["total_seconds"] for s in seeds) / n
    oracle_mean = sum(by_seed[s]["oracle"]["total_seconds"] for s in seeds) / n
    largest = max(by_problem, key=by_problem.get) if by_problem else None
    return {
        "mean_seconds": sum(gap.values()),
        "parts": gap,
        "largest_seed": largest,
        "largest_mean_seconds": by_problem[largest] / n if largest is not None else None,
        "ratio_with_oracles_failing_plans": (pigi_mean - gap["failing_plans"]) / oracle_mean
        if oracle_mean
        else None,
    }


def set_aside(row: dict) -> bool:
    """Whether a solved row's solution was a plan the planner had set aside: tried after
    every plan over its batch's floor (`AttemptPass.SET_ASIDE`). Rows made before the
    planner said so: whether it was scored under the threshold."""
    if not row["success"]:
        return False
    if "solution_tried_in" in row:
        return row["solution_tried_in"] == AttemptPass.SET_ASIDE
    return row.get("solution_score") is not None and row["solution_score"] < THRESHOLD


def _pigi(by_seed, seeds, planners) -> dict:
    pigi = {s: by_seed[s]["pigi"] for s in seeds}
    total = sum(r["total_seconds"] for r in pigi.values()) or 1.0
    deferred = [s for s, r in pigi.items() if set_aside(r)]
    worst = sorted(pigi, key=lambda s: -pigi[s]["total_seconds"])[:3]
    facts = {
        "deferred_seeds": deferred,
        "deferred_time_share": sum(pigi[s]["total_seconds"] for s in deferred) / total,
        "worst_seeds": worst,
        "worst_time_share": sum(pigi[s]["total_seconds"] for s in worst) / total,
        "slower_than": {},
    }
    for name in BASELINES:
        if name not in planners:
            continue
        base = {s: by_seed[s][name] for s in seeds}
        slower = [s for s in seeds if pigi[s]["total_seconds"] > base[s]["total_seconds"]]
        # more failed plans than the baseline: the order; else a longer or luckless plan
        by_order = [s for s in slower if _failed(pigi[s]) > _failed(base[s])]
        facts["slower_than"][name] = {
            "by_order": by_order,
            "otherwise": [s for s in slower if s not in by_order],
        }
    return facts


def _failed(row: dict) -> int:
    return (row.get("plans_refined") or 0) - int(bool(row["success"]))


def explain(summary: dict) -> list[str]:
    """Sentences for summary.md: the cause of each missed target and what would close it."""
    d, targets = summary["diagnosis"], summary["targets"]
    lines = []
    if d["unsolved"]:
        cases = ", ".join(
            f"{u['planner']} on {u['seed']} ({u['plans_refined']} plans, {u['total_seconds']} s)"
            for u in d["unsolved"]
        )
        lines.append(
            f"- Unsolved: {cases}. A baseline or Oracle miss is refinement's (the time cap, or "
            "a feasible plan whose samplers ran out), not the model's: more refinement success "
            "or a larger cap closes it. A PIGI-only miss is the model's ordering."
        )
        missed = {(u["planner"], u["seed"]) for u in d["unsolved"]}
        blind = sorted(s for p, s in missed if p == "oracle" and ("baseline", s) in missed)
        if blind:
            labeller = (
                "run whose labels it was given"
                if summary.get("labels_given")
                else "Baseline's run, which labels its problem for it,"
            )
            lines.append(
                f"- The Oracle had no feasible label on {', '.join(map(str, blind))}: the "
                f"{labeller} found no plan that refines, so the Oracle refined in length order "
                "like the Baseline."
            )
    if d.get("not_valid"):
        cases = ", ".join(
            f"{v['planner']} on {v['seed']} ({v['violation'] or 'no verdict in the row'})"
            for v in d["not_valid"]
        )
        lines.append(
            f"- Not valid: {cases}. The validator's replay refused what the refiner accepted "
            "(a refinement check looser than the validator's), or the row was never replayed "
            "(rows from older code: rerun them); not the model's."
        )
    share = {p: v for p, v in d["wasted_share"].items() if v is not None}
    if share:
        lines.append(
            "- Refinement time spent on plans that failed: "
            + ", ".join(f"{p} {100 * v:.0f}%" for p, v in share.items())
            + "."
        )
    pigi = d.get("pigi")
    if pigi is None:
        return lines
    missed = [k for k, v in targets.items() if k.startswith("pigi") and v["met"] is False]
    if pigi["deferred_seeds"]:
        lines.append(
            f"- On {len(pigi['deferred_seeds'])} problems ({_seeds(pigi['deferred_seeds'])}) "
            "the plan that refined was one PIGI had set aside (scored under its batch's "
            "floor, or demoted after a failure), so it refined every plan over the floor "
            f"first; they take {100 * pigi['deferred_time_share']:.0f}% of PIGI's time. "
            "Those it scored low are the model's misses on feasible plans (its validation "
            "metrics: docs/model.md)."
        )
    lines.append(
        f"- PIGI's three slowest problems ({_seeds(pigi['worst_seeds'])}) take "
        f"{100 * pigi['worst_time_share']:.0f}% of its total time."
    )
    if pigi.get("over_oracle"):
        lines.append(_over_oracle(pigi["over_oracle"]))
    for name, slower in pigi["slower_than"].items():
        if slower["by_order"]:
            lines.append(
                f"- PIGI is slower than {name} and refined more failing plans on "
                f"{len(slower['by_order'])} problems ({_seeds(slower['by_order'])}): there it "
                f"ranked infeasible plans above the feasible one {name} reached."
            )
        if slower["otherwise"]:
            lines.append(
                f"- PIGI is slower than {name} without refining more failing plans on "
                f"{len(slower['otherwise'])} problems ({_seeds(slower['otherwise'])}): it "
                "chose a different feasible plan that took longer to refine (e.g. one more "
                "door pulled), or its samples were less lucky."
            )
    ceiling = _cut_ceiling(summary)
    if ceiling:
        lines.append(ceiling)
    if missed:
        lines.append(
            "- Missed: " + ", ".join(m.replace("_", " ") for m in missed) + ". The causes "
            "above are the model's ordering unless a baseline or Oracle miss is listed, or "
            "the Oracle itself misses the target."
        )
    return lines


def _over_oracle(gap: dict) -> str:
    parts = ", ".join(f"{_PART_TEXT[k]} {v:+.2f} s" for k, v in gap["parts"].items())
    line = (
        f"- PIGI's mean is {gap['mean_seconds']:+.2f} s per problem against the Oracle's: {parts}."
    )
    if gap["largest_seed"] is not None:
        line += f" {gap['largest_seed']} alone adds {gap['largest_mean_seconds']:+.2f} s of it."
    if gap["ratio_with_oracles_failing_plans"] is not None:
        line += (
            " Had its failing plans cost what the Oracle's did, PIGI's mean would be "
            f"{gap['ratio_with_oracles_failing_plans']:.2f}x the Oracle's."
        )
    return line


CUT_TARGET = "pigi_cuts_mean_vs_baseline_paper_by_80_percent"


def _cut_ceiling(summary: dict) -> str | None:
    """Where PIGI misses the cut against the paper's baseline and the Oracle (the order that
    refines only feasible plans, at the same refinement costs) misses it too, no order of
    these plans reaches it: the sentence that says so, else None."""
    target = summary["targets"].get(CUT_TARGET)
    oracle = summary["cuts"].get("oracle_vs_baseline_paper_mean")
    if not target or target["met"] is not False or oracle is None:
        return None
    if oracle >= target["at_least"]:
        return (
            f"- The Oracle cuts baseline-paper's mean by {100 * oracle:.0f}%: a better order "
            f"of the same plans would reach the {100 * target['at_least']:.0f}% target."
        )
    return (
        f"- The Oracle itself cuts baseline-paper's mean by only {100 * oracle:.0f}%: no order "
        f"of these plans reaches the {100 * target['at_least']:.0f}% target at these "
        "refinement costs; what is left is refinement's speed (and the cost of scoring), "
        "not the model's order."
    )


def _seeds(seeds: list[int]) -> str:
    return ", ".join(str(s) for s in seeds)
