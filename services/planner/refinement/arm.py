"""Arm pieces every manipulation sampler uses: IK with a straight Cartesian approach, OMPL
motions between the tucked arm and the approach, and the retreat back along the line."""

from __future__ import annotations

import itertools

import numpy as np

from services.planner.refinement.collision import Attachment, Scope
from services.planner.refinement.context import Context
from services.planner.refinement.frames import offset
from services.planner.refinement.motion import Conf, interpolate, plan_arm_motion
from shared.schemas.outcome import Sampler
from shared.schemas.solution import MAX_ARM_STEP
from shared.world.robot import TUCKED_ARM

APPROACH = 0.08  # straight-line approach and retreat, metres
# Into or out of a storage space the straight line is longer: it starts outside the front,
# so the OMPL motion runs in open space rather than threading the fridge's opening.
SPACE_APPROACH = 0.24
APPROACH_STEP = 0.01  # metres between the line's IK waypoints
IK_BRANCHES = 8  # arm postures tried at one grasp before the grasp is given up
MAX_JOINT_JUMP = 0.6  # rad between IK waypoints 1 cm apart: more means IK changed branch


def valid_fn(
    ctx: Context,
    held: Attachment | None,
    allowed: frozenset[str] = frozenset(),
    scope: Scope | None = None,
):
    """Validity of arm configurations at the current base pose (checked already), against
    the bodies within the arm's reach from it (`scope`, taken here unless given). Only the
    arm and what it holds move while it is used, so the other bodies' boxes are taken
    once."""
    scope = scope or ctx.checker.scope(held)

    def valid(q) -> bool:
        ctx.world.robot.set_arm(q)
        return ctx.checker.free(
            held, allowed, base_moved=False, bodies=scope.bodies, still=scope.still
        )

    return valid


def motion(ctx: Context, start: Conf, goal: Conf, held: Attachment | None) -> list[Conf] | None:
    return plan_arm_motion(
        start, goal, ctx.lower, ctx.upper, valid_fn(ctx, held), ctx.budget.motion_checks, ctx.rng
    )


def reach(
    ctx: Context,
    base,
    grasp_pos,
    quat,
    approach: np.ndarray,
    index: int,
    held: Attachment | None,
    allowed: frozenset[str],
    distance: float = APPROACH,
) -> tuple[list[Conf], list[Conf]] | None:
    """IK at the grasp and pre-grasp (`distance` back along the approach), a
    collision-free straight approach, and an OMPL motion from the tucked arm to the
    pre-grasp. Returns (motion, approach) paths.

    The hand alone is tried first, at the grasp and along the line: where it does not fit,
    no arm posture does, and the IK of the line is not solved."""
    ctx.world.robot.set_base(*base)
    scope = ctx.checker.scope(held)
    targets = line_targets(grasp_pos, approach, distance)
    if not ctx.checker.hand_free(hand_frames(quat, targets), held, allowed, scope):
        ctx.fail(index, Sampler.APPROACH)
        return None
    valid_near = valid_fn(ctx, held, allowed, scope)
    found = _approach_line(ctx, grasp_pos, quat, targets, valid_near, index)
    if found is None:
        return None
    q_pre, line = found
    path = motion(ctx, TUCKED_ARM, q_pre, held)
    if path is None:
        ctx.fail(index, Sampler.ARM_MOTION)
        return None
    return path, line


def line_targets(grasp_pos, approach, distance: float) -> list[tuple[float, float, float]]:
    """The hand's positions along a straight approach, APPROACH_STEP apart: from the
    pre-grasp (`distance` back along `approach`) to the grasp itself."""
    steps = max(1, round(distance / APPROACH_STEP))
    return [offset(grasp_pos, approach, -distance * (1 - t / steps)) for t in range(steps + 1)]


def hand_frames(quat, targets: list[tuple[float, float, float]]) -> list:
    """The grasp frames the hand passes on a straight approach through `targets` (from
    `line_targets`): the grasp itself first, where a blocked hand is most often met, then
    the line from the pre-grasp in."""
    return [(targets[-1], quat), *((target, quat) for target in targets[:-1])]


def _approach_line(ctx: Context, grasp_pos, quat, targets, valid_near, index):
    """The pre-grasp and a collision-free straight line from it to the grasp through
    `targets`, trying up to IK_BRANCHES arm postures at the grasp; None (and the failing
    step counted) if none works."""
    sampler = Sampler.INVERSE_KINEMATICS
    for q_grasp in itertools.islice(ctx.ik.solutions(grasp_pos, quat), IK_BRANCHES):
        if not valid_near(q_grasp):
            sampler = Sampler.APPROACH
            continue
        q_pre = ctx.ik.solve(targets[0], quat, seed=q_grasp, restart=False)  # same branch
        if q_pre is None:
            continue
        sampler = Sampler.APPROACH
        line = _cartesian_line(ctx, quat, targets, q_pre, valid_near)
        if line is not None:
            return q_pre, line
    ctx.fail(index, sampler)
    return None


def _cartesian_line(ctx: Context, quat, targets, q_pre, valid) -> list | None:
    """Joint waypoints moving the hand in a straight line through `targets`,
    each solved by IK from the one before (so the path stays on one IK branch), joined in
    joint space so no joint steps more than MAX_ARM_STEP, and every one `valid`; None at
    the first that is not (or where IK fails). Each piece is checked as it is solved, in
    the line's order, so a line blocked near its start stops there instead of solving the
    rest first: the same checks in the same order as checking the whole line after, and IK
    from a given seed draws nothing (a failing pick spent most of its time on the IK of
    lines already blocked)."""
    line = [tuple(q_pre)]
    if not valid(line[0]):
        return None
    waypoint = q_pre  # the last IK waypoint: the next one's seed
    for target in targets[1:]:
        q = ctx.ik.solve(target, quat, seed=waypoint, restart=False)
        if q is None or max(abs(np.asarray(q) - waypoint)) > MAX_JOINT_JUMP:
            return None
        piece = interpolate([waypoint, q], MAX_ARM_STEP)[1:]
        if not all(valid(x) for x in piece):
            return None
        line += piece
        waypoint = q
    return line


def retreat(
    ctx: Context,
    line: list[Conf],
    held: Attachment | None,
    index: int,
    touching: frozenset[str] = frozenset(),
) -> list[Conf] | None:
    """Back out along the approach line, then an OMPL motion to the tucked arm."""
    back = list(reversed(line))
    near = valid_fn(ctx, held, touching)
    if not all(near(q) for q in back):
        ctx.fail(index, Sampler.RETREAT)
        return None
    path = motion(ctx, back[-1], TUCKED_ARM, held)
    if path is None:
        ctx.fail(index, Sampler.ARM_MOTION)
    return path
