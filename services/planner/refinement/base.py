"""The base sampler: inverse reachability for a base pose, and collision-free base paths
with the arm tucked."""

from __future__ import annotations

import itertools
import math

import numpy as np

from services.planner.refinement.collision import Attachment
from services.planner.refinement.context import Context
from shared.schemas.outcome import Sampler
from shared.schemas.solution import MAX_BASE_STEP, MAX_BASE_TURN
from shared.world.robot import TUCKED_ARM

ROOM_X = -0.9  # open floor in front of the furniture, for base detours
BASE_REACH = (0.35, 0.9)  # base centre to target, horizontally, for inverse reachability
BASE_SIDE = 0.35  # lateral spread of sampled base poses
BASE_YAW_SPREAD = 0.35  # rad around facing the target
BASE_DRAWS = 8
FROM_ABOVE = 0.85  # a hand pointing down more steeply than this reaches from above

BasePose = tuple[float, float, float]


def base_for(
    ctx: Context, target, approach: np.ndarray, index: int, held: Attachment | None
) -> BasePose | None:
    """Inverse reachability: a collision-free base pose behind the approach direction."""
    d = np.array([approach[0], approach[1]])
    if np.linalg.norm(d) < 1e-6 or abs(approach[2]) > FROM_ABOVE:
        d = np.array([1.0, 0.0])  # from above, the base stands on the room side
    d /= np.linalg.norm(d)
    robot = ctx.world.robot
    for _ in range(BASE_DRAWS):
        r = ctx.rng.uniform(*BASE_REACH)
        side = ctx.rng.uniform(-BASE_SIDE, BASE_SIDE)
        xy = np.array(target[:2]) - r * d + side * np.array([-d[1], d[0]])
        yaw = math.atan2(d[1], d[0]) + ctx.rng.uniform(-BASE_YAW_SPREAD, BASE_YAW_SPREAD)
        base = (float(xy[0]), float(xy[1]), float(yaw))
        robot.set_base(*base)
        robot.set_arm(TUCKED_ARM)
        if ctx.checker.free(held):
            return base
    ctx.fail(index, Sampler.BASE_POSE)
    return None


def base_path(
    ctx: Context, start: BasePose, goal: BasePose, held: Attachment | None, index: int
) -> list[BasePose] | None:
    """A collision-free base path with the arm tucked: straight if that is free; else
    turn on the spot at one end; else back out into the room (-x), across, and in
    again (turning out in the open)."""
    safe_x = min(start[0], goal[0], ROOM_X)
    routes = (
        [start, goal],
        [start, (start[0], start[1], goal[2]), goal],  # turn first, then drive
        [start, (goal[0], goal[1], start[2]), goal],  # drive, then turn
        [start, (safe_x, start[1], start[2]), (safe_x, goal[1], goal[2]), goal],
        [start, (safe_x, start[1], 0.0), (safe_x, goal[1], 0.0), goal],
    )
    for corners in routes:
        path = _polyline(ctx, corners, held)
        if path is not None:
            return path
    ctx.fail(index, Sampler.BASE_MOTION)
    return None


def _polyline(ctx: Context, corners, held: Attachment | None) -> list[BasePose] | None:
    """The corners joined by straight drives that turn as they go, every waypoint checked;
    steps stay within the validator's MAX_BASE_STEP and MAX_BASE_TURN."""
    robot = ctx.world.robot
    path = [corners[0]]
    for a, b in itertools.pairwise(corners):
        turn = math.remainder(b[2] - a[2], 2 * math.pi)
        steps = max(
            1,
            math.ceil(math.dist(a[:2], b[:2]) / MAX_BASE_STEP),
            math.ceil(abs(turn) / MAX_BASE_TURN),
        )
        for t in range(1, steps + 1):
            s = t / steps
            base = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * turn)
            robot.set_base(*base)
            robot.set_arm(TUCKED_ARM)
            if not ctx.checker.free(held):
                return None
            path.append(base)
    return path
