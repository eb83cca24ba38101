"""How far a target's value would move on other problems: a paired bootstrap over the
problems of an evaluation.

Each resample draws as many problems as were run, with replacement, and every planner's
row of a drawn problem comes with it, so the planners stay compared on the same problems.
The resamples come from a seeded generator: an interval is a function of the rows alone.
It says what other problems of the same set would give; it does not say what another hour
of the machine would (the same decisions run a third faster or slower, docs/model.md).
"""

from __future__ import annotations

import numpy as np

from services.evaluation import measures

RESAMPLES = 2000
LEVEL = 0.90  # the share of resampled values between an interval's ends
SEED = 0


def _bounds(values: np.ndarray) -> list[float] | None:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return None
    tail = 100 * (1 - LEVEL) / 2
    low, high = np.percentile(values, [tail, 100 - tail])
    return [float(low), float(high)]


def target_intervals(by_seed: dict, seeds: list[int], planners: list[str]) -> dict:
    """The bootstrap interval of each target judged on means (`report._targets`' names),
    for the targets whose planners were run; none with fewer than two problems, and none
    for the share of the Oracle's saving when some resampled set has the Oracle no faster
    than the baseline (the share's denominator then crosses zero)."""
    if len(seeds) < 2 or "pigi" not in planners:
        return {}
    rng = np.random.default_rng(SEED)
    drawn = rng.integers(0, len(seeds), size=(RESAMPLES, len(seeds)))
    means = {
        p: np.array([by_seed[s][p]["total_seconds"] for s in seeds])[drawn].mean(axis=1)
        for p in planners
    }
    pigi = means["pigi"]
    out = {}
    with np.errstate(divide="ignore", invalid="ignore"):
        if "oracle" in means:
            out["pigi_mean_within_1.2x_oracle"] = _bounds(measures.ratio(pigi, means["oracle"]))
        if "baseline-paper" in means:
            out["pigi_cuts_mean_vs_baseline_paper_by_80_percent"] = _bounds(
                measures.cut(pigi, means["baseline-paper"])
            )
        if "baseline" in means and "oracle" in means:
            base, oracle = means["baseline"], means["oracle"]
            if np.all(base > oracle):  # else the share has no sign to trust: no interval
                out["pigi_achieves_70_percent_of_oracle_saving_vs_baseline"] = _bounds(
                    measures.saving_share(base, pigi, oracle)
                )
    return {name: bounds for name, bounds in out.items() if bounds is not None}
