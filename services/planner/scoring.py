"""Scorers: how the batch-sorted planner orders task plans.

A scorer maps a batch of task plans to feasibility scores in [0, 1]. `baseline` trusts
every plan (the planner then refines in ascending length, as the paper's Baseline);
`oracle` reads labels recorded offline. PIGINet plugs in through the same protocol.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Protocol

from shared.schemas import Problem, TaskPlan


class Scorer(Protocol):
    name: str

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]: ...


def problem_key(problem: Problem) -> str:
    return f"{problem.problem_set}:{problem.seed}"


class BaselineScorer:
    """Length order (every plan scores 1; ties go shorter first). Named for the planner
    it serves: `baseline`, or `baseline-paper` (the same order, run without the precheck)."""

    def __init__(self, name: str = "baseline") -> None:
        self.name = name

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]:
        return [1.0] * len(plans)


class OracleScorer:
    """Scores from recorded labels: 1.0 for skeletons known feasible, else 0.0.

    Label file: `{"labels": {"table-to-fridge:7": {"<skeleton>": 1, ...}, ...}}`.
    """

    name = "oracle"

    def __init__(self, labels: dict[str, dict[str, float]]) -> None:
        self.labels = labels

    @classmethod
    def from_file(cls, path: str | Path) -> OracleScorer:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ValueError(f"{path}: cannot read oracle labels: {err}") from None
        labels = data.get("labels") if isinstance(data, dict) else None
        if not isinstance(labels, dict):
            raise ValueError(f"{path}: labels: expected an object of problem keys")
        return cls(labels)

    def score(self, problem: Problem, plans: list[TaskPlan]) -> list[float]:
        key = problem_key(problem)
        if key not in self.labels:
            raise KeyError(f"oracle has no labels for problem {key}")
        known = self.labels[key]
        return [float(known.get(p.skeleton, 0.0)) for p in plans]
