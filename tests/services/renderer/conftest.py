"""Shared scenes for the renderer tests (small, hand-made, fast to render)."""

from __future__ import annotations

import pytest

from shared.schemas import Pose, Problem
from tests.builders import one_fridge_problem


def tomato_in_fridge(door_angle: float) -> Problem:
    """The one-fridge problem with the tomato standing inside the fridge."""
    problem = one_fridge_problem(door_angle)
    scene = problem.scene
    fridge = scene.body("fridge1")
    bodies = [
        b.model_copy(
            update={"pose": Pose(x=fridge.pose.x, y=fridge.pose.y, z=fridge.pose.z + 0.02)}
        )
        if b.name == "tomato1"
        else b
        for b in scene.bodies
    ]
    return problem.model_copy(update={"scene": scene.model_copy(update={"bodies": bodies})})


@pytest.fixture(scope="session")
def open_problem() -> Problem:
    return one_fridge_problem(door_angle=1.2)
