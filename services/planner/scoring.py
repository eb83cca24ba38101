"""Scorers: how the batch-sorted planner orders task plans.

A scorer maps a batch of task plans to feasibility scores in [0, 1]. `baseline` trusts
every plan (the planner then refines in ascending length, as the paper's Baseline);
`oracle` reads labels recorded offline. PIGINet plugs in through the same protocol.

A scorer may also have `prepare(problem)`: the work it does per problem whatever the plans
(PIGINet renders the scene and encodes its objects). The planner runs it in a background
thread while K* looks for the first batch (`Preparation`), so it costs the planner only
what K* does not hide; `score` must give the same scores whether or not it ran.

A scorer whose scores are feasibility odds says so with `probabilities = True` (PIGINet's,
the Oracle's labels); the planner may then retry a plan that failed as soon as its odds
after the failure beat the next plan's score (`PlannerConfig.early_retries`). The
Baseline's 1.0 for every plan is no such odds.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Protocol

from shared.schemas import Problem, TaskPlan


class Scorer(Protocol):
    name: str

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]: ...


class Preparation:
    """A scorer's `prepare(problem)` in a background thread; nothing for scorers without
    one. Its errors are dropped: `score` meets the same trouble and reports it where the
    planner handles it (a scorer service down: `ScorerUnavailable`)."""

    def __init__(self, scorer: Scorer, problem: Problem) -> None:
        self.seconds = 0.0  # how long the preparation ran, wherever it overlapped
        self._thread: threading.Thread | None = None
        prepare = getattr(scorer, "prepare", None)
        if prepare is not None:
            self._thread = threading.Thread(
                target=self._run, args=(prepare, problem), name="scorer-prepare", daemon=True
            )
            self._thread.start()

    def _run(self, prepare, problem: Problem) -> None:
        start = time.perf_counter()
        try:
            prepare(problem)
        except Exception:  # score meets it again and reports it (see the class doc)
            pass
        finally:
            self.seconds = time.perf_counter() - start

    def wait(self) -> None:
        if self._thread is not None:
            self._thread.join()


def problem_key(problem: Problem) -> str:
    return f"{problem.problem_set}:{problem.seed}"


class BaselineScorer:
    """Length order (every plan scores 1; ties go shorter first). Named for the planner
    it serves: `baseline`, or `baseline-paper` (the same order, run without the precheck)."""

    probabilities = False  # 1.0 for every plan: an order, not odds

    def __init__(self, name: str = "baseline") -> None:
        self.name = name

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]:
        return [1.0] * len(plans)


class OracleScorer:
    """Scores from recorded labels: 1.0 for skeletons known feasible, else 0.0.

    Label file: `{"labels": {"table-to-fridge:7": {"<skeleton>": 1, ...}, ...}}`.
    """

    name = "oracle"
    probabilities = True  # a label is the odds, known

    def __init__(self, labels: dict[str, dict[str, float]]) -> None:
        self.labels = labels

    @classmethod
    def from_file(cls, path: str | Path) -> OracleScorer:
        return cls(read_labels(Path(path)))

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]:
        key = problem_key(problem)
        if key not in self.labels:
            raise KeyError(f"oracle has no labels for problem {key}")
        known = self.labels[key]
        return [float(known.get(p.skeleton, 0.0)) for p in plans]


def read_labels(path: Path) -> dict[str, dict[str, float]]:
    """The labels an `oracle_labels.json` holds, by problem key (`set:seed`); ValueError,
    naming what is wrong, for a file that is not one."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: cannot read oracle labels: {err}") from None
    labels = data.get("labels") if isinstance(data, dict) else None
    if not isinstance(labels, dict):
        raise ValueError(f"{path}: labels: expected an object of problem keys")
    for key, known in labels.items():
        if not isinstance(known, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in known.values()
        ):
            raise ValueError(f"{path}: labels.{key}: expected an object of plans and numbers")
    return labels
