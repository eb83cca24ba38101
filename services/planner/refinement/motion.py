"""Arm motion planning with OMPL's RRTConnect in the joint space of the torso and the Panda arm."""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from shared.schemas.solution import MAX_ARM_STEP

ou.setLogLevel(ou.LogLevel.LOG_WARN)

Conf = tuple[float, ...]
PLANNER_STRIDE = 2.0  # OMPL's edge-check spacing, in output resolutions
SIMPLIFY_CHECKS = 400  # shortcutting converges fast; more checks buy little here
WALL_SECONDS_PER_CHECK = 0.005  # the safety cap: about 20x a typical check
# OMPL seeds every generator it creates (samplers, the simplifier's) from one process-wide
# seed sequence. Reseeding that sequence just before a query's setup makes every generator
# of the query a function of our seed alone; the lock keeps threads from interleaving.
_SEEDING = threading.Lock()


def plan_arm_motion(
    start: Conf,
    goal: Conf,
    lower: np.ndarray,
    upper: np.ndarray,
    valid: Callable[[Conf], bool],
    checks: int,
    rng: np.random.Generator,
    resolution: float = MAX_ARM_STEP,
) -> list[Conf] | None:
    """A collision-free joint path from start to goal, or None within `checks` validity
    checks. The budget counts work, not seconds, so the outcome does not depend on how
    busy the machine is (a generous wall-clock cap guards against a stuck planner). OMPL's
    sampling is seeded from `rng`, so the path depends only on the inputs and `rng`.

    OMPL checks its edges at twice `resolution` (in the L2 metric); the simplified path is
    then interpolated so consecutive waypoints differ by at most `resolution` rad per
    joint, which is what the validator replays, and every one of those is checked here.
    """
    if not (valid(start) and valid(goal)):
        return None
    if _segment_valid(start, goal, valid, resolution):
        return interpolate([start, goal], resolution)
    with _SEEDING:
        ou.setLogLevel(ou.LogLevel.LOG_NONE)  # OMPL warns that reseeding is late: not for us
        ou.RNG.setSeed(int(rng.integers(1, 2**31 - 1)))
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
        return _solve(start, goal, lower, upper, valid, checks, resolution)


def _solve(start, goal, lower, upper, valid, checks: int, resolution: float) -> list[Conf] | None:
    dim = len(start)
    space = ob.RealVectorStateSpace(dim)
    bounds = ob.RealVectorBounds(dim)
    for i in range(dim):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    extent = float(np.linalg.norm(upper - lower))
    space.setLongestValidSegmentFraction(PLANNER_STRIDE * resolution / extent)
    setup = og.SimpleSetup(space)
    used = 0

    def counted(state) -> bool:
        nonlocal used
        used += 1
        return valid(tuple(state[i] for i in range(dim)))

    setup.setStateValidityChecker(counted)
    deadline = time.perf_counter() + WALL_SECONDS_PER_CHECK * checks

    def budget(limit: int):
        return ob.PlannerTerminationCondition(
            lambda: used >= limit or time.perf_counter() > deadline
        )

    a, b = space.allocState(), space.allocState()
    for i in range(dim):
        a[i], b[i] = start[i], goal[i]
    setup.setStartAndGoalStates(a, b)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    if not setup.solve(budget(checks)) or not setup.haveExactSolutionPath():
        return None
    setup.simplifySolution(budget(used + SIMPLIFY_CHECKS))
    path = setup.getSolutionPath()
    states = [tuple(path.getState(k)[i] for i in range(dim)) for k in range(path.getStateCount())]
    waypoints = interpolate(states, resolution)
    return waypoints if all(valid(q) for q in waypoints) else None


def interpolate(states: list[Conf], resolution: float) -> list[Conf]:
    """The states joined by straight lines, no joint moving more than `resolution` a step."""
    out: list[Conf] = [tuple(states[0])]
    for a, b in itertools.pairwise(states):
        a_, b_ = np.asarray(a), np.asarray(b)
        steps = max(1, int(np.ceil(np.max(np.abs(b_ - a_)) / resolution)))
        out += [tuple(float(v) for v in a_ + (b_ - a_) * t / steps) for t in range(1, steps + 1)]
    return out


def _segment_valid(a: Conf, b: Conf, valid: Callable[[Conf], bool], resolution: float) -> bool:
    return all(valid(q) for q in interpolate([a, b], resolution))
