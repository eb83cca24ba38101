"""The planner's preparation hook: a scorer's `prepare` runs in a background thread beside
K* and before its first `score`; scorers without one, or whose preparation fails, plan as
before."""

from __future__ import annotations

import threading
import time

from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.scoring import BaselineScorer, Preparation
from tests.builders import one_fridge_problem


class PreparingScorer(BaselineScorer):
    """The Baseline's scores, with a preparation that takes a while and says when it ran."""

    def __init__(self, fails: bool = False) -> None:
        super().__init__(name="pigi")
        self.fails = fails
        self.prepared: list[tuple[str, str]] = []  # (problem key, thread name)
        self.done = threading.Event()
        self.scored_after_prepare: list[bool] = []

    def prepare(self, problem) -> None:
        time.sleep(0.1)
        self.prepared.append(
            (f"{problem.problem_set}:{problem.seed}", threading.current_thread().name)
        )
        self.done.set()
        if self.fails:
            raise ConnectionError("scorer service down")

    def score(self, problem, plans):
        self.scored_after_prepare.append(self.done.is_set())
        return super().score(problem, plans)


def test_the_planner_prepares_beside_task_planning():
    problem = one_fridge_problem(door_angle=2.0, seed=3)
    scorer = PreparingScorer()
    solution = plan(problem, scorer, PlannerConfig(seed=0))
    s = solution.statistics
    assert s.success
    assert scorer.prepared == [("table-to-fridge:3", "scorer-prepare")]
    assert scorer.scored_after_prepare and all(scorer.scored_after_prepare)
    assert s.scoring_preparation_seconds >= 0.1
    # K* (a subprocess, at least a few tenths of a second) hid the preparation
    assert s.scoring_seconds < s.scoring_preparation_seconds


def test_a_failed_preparation_leaves_scoring_to_score():
    scorer = PreparingScorer(fails=True)
    solution = plan(one_fridge_problem(door_angle=2.0), scorer, PlannerConfig(seed=0))
    assert solution.statistics.success and scorer.scored_after_prepare


def test_scorers_without_prepare_need_nothing():
    preparation = Preparation(BaselineScorer(), one_fridge_problem())
    preparation.wait()
    assert preparation.seconds == 0.0
    solution = plan(one_fridge_problem(door_angle=2.0), BaselineScorer(), PlannerConfig(seed=0))
    assert solution.statistics.success and solution.statistics.scoring_preparation_seconds == 0.0


def test_a_label_file_that_is_not_one_names_what_is_wrong(tmp_path):
    import pytest

    from services.planner.scoring import OracleScorer

    path = tmp_path / "labels.json"
    for text, wrong in (("nope", "cannot read"), ('{"labels": []}', "labels:"),
                        ('{"labels": {"s:1": {"p": "x"}}}', "labels.s:1")):  # fmt: skip
        path.write_text(text)
        with pytest.raises(ValueError, match=wrong):
            OracleScorer.from_file(path)
    path.write_text('{"labels": {"s:1": {"p": 1, "q": 0.0}}}')
    assert OracleScorer.from_file(path).labels == {"s:1": {"p": 1, "q": 0.0}}
