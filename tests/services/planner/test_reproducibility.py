"""A plan's refinement depends only on (problem, skeleton, seed): never on what the process
refined before it (OMPL's process-wide generator included)."""

import json
import subprocess
import sys

import pytest

from services.planner.refinement.refiner import Refiner
from shared.schemas import TaskPlan
from tests.builders import one_fridge_problem

A = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"
B = "pick(tomato1) place(tomato1, fridge1::space1)"
C = "pull(fridge1::door1) pick(tomato1) place(tomato1, table1)"


def _fingerprint(result) -> dict:
    return {
        "status": str(result.status),
        "attempts": result.attempts,
        "failed_action": result.failed_action,
        "segments": [s.model_dump(mode="json") for s in result.segments],
    }


def _refine_in_order(skeletons: list[str], seed: int = 0) -> dict:
    """Refine the plans in order in one Refiner (precheck off, so B samples and fails);
    the fingerprint of the last."""
    with Refiner(one_fridge_problem(door_angle=0.0), seed=seed, precheck=False) as refiner:
        results = [refiner.refine(TaskPlan.parse(s)) for s in skeletons]
    return _fingerprint(results[-1])


def test_a_plan_refines_the_same_after_other_plans():
    alone = _refine_in_order([A])
    after = _refine_in_order([B, C, A])
    assert alone["status"] == "success"
    assert alone == after


def test_the_seed_changes_the_samples():
    assert _refine_in_order([A], seed=0)["segments"] != _refine_in_order([A], seed=1)["segments"]


_SCRIPT = """
import json, sys
from tests.services.planner.test_reproducibility import _refine_in_order
print(json.dumps(_refine_in_order(sys.argv[1:])))
"""


def _in_fresh_process(skeletons: list[str]) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", _SCRIPT, *skeletons], capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_plan_refines_the_same_in_a_fresh_process_and_after_others():
    fresh = _in_fresh_process([A])
    assert fresh["status"] == "success"
    assert fresh == _in_fresh_process([B, C, A]) == _refine_in_order([C, B, A])
