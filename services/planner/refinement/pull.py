"""The pull sampler: grasp a door's handle, then open the door to a sampled angle with the
arm held still and the holonomic base following the handle's arc (as a person walks a
door open)."""

from __future__ import annotations

import itertools
import math

import numpy as np

from services.planner.refinement import arm, base
from services.planner.refinement.collision import COLLISION_TOLERANCE
from services.planner.refinement.context import Context, Step
from services.planner.refinement.frames import gripper_orientation
from shared.domain.door_arcs import opening_floor
from shared.schemas import Action
from shared.schemas.outcome import Sampler
from shared.schemas.solution import MAX_BASE_STEP, MAX_BASE_TURN, MAX_DOOR_STEP, Binding, Segment
from shared.world.robot import TUCKED_ARM

BLOCKING_DEPTH = COLLISION_TOLERANCE / 2  # stricter than the validator, as every check here
BACK_STEPS = 4  # waypoints of the base backing off the handle, APPROACH in all


def handle(ctx: Context, door: str, angle: float):
    """World grasp pose of a door's handle at `angle`: approach into the door face. Leaves
    the door at `angle`."""
    body_name, _, link = door.partition("::")
    body = ctx.scene.body(body_name)
    spec = next(ln for ln in body.links if ln.name == link)
    bar = spec.shapes[1].pose  # the handle's bar, in the door's hinge frame
    world = ctx.world
    world.set_door(door, angle)
    c = world.client
    state = c.getLinkState(world.body_ids[body_name], world.link_indices[(body_name, link)])
    frame_pos, frame_quat = state[4], state[5]
    pos, _ = c.multiplyTransforms(frame_pos, frame_quat, bar.position, (0, 0, 0, 1))
    rot = np.array(c.getMatrixFromQuaternion(frame_quat)).reshape(3, 3)
    approach = -rot[:, 0]  # into the door
    return pos, gripper_orientation(approach, rot[:, 1]), approach


def pull(ctx: Context, action: Action, index: int) -> Step | None:
    (door,) = action.args
    world = ctx.world
    body_name, _, link = door.partition("::")
    spec = next(ln for ln in ctx.scene.body(body_name).links if ln.name == link)
    a0 = world.door_angle(door)
    lo = opening_floor(a0, spec.joint.upper)
    if lo <= a0 + 0.1:
        ctx.fail(index, Sampler.DOOR_ANGLE)
        return None
    a1 = float(ctx.rng.uniform(lo, spec.joint.upper))
    pos, quat, approach = handle(ctx, door, a0)
    start_base = world.robot.base()
    at = base.base_for(ctx, pos, approach, index, None)
    if at is None:
        return None
    allowed = frozenset({door})
    reached = arm.reach(ctx, at, pos, quat, approach, index, None, allowed)
    if reached is None:
        return None
    motion, line = reached
    q_hold = line[-1]
    arc_base, arc_angles = _arc(ctx, door, a0, a1, at, pos, approach)
    for b, angle in zip(arc_base[1:], arc_angles[1:], strict=True):
        world.set_door(door, angle)
        world.robot.set_base(*b)
        world.robot.set_arm(q_hold)
        if not ctx.checker.free(None, allowed) or _door_blocked(ctx, door):
            ctx.fail(index, Sampler.PULL_ARC)
            return None
    end = arc_base[-1]
    _, _, end_approach = handle(ctx, door, a1)
    back = [
        (
            end[0] - end_approach[0] * arm.APPROACH * t / BACK_STEPS,
            end[1] - end_approach[1] * arm.APPROACH * t / BACK_STEPS,
            end[2],
        )
        for t in range(BACK_STEPS + 1)
    ]
    for b in back:
        world.robot.set_base(*b)
        if not ctx.checker.free(None, allowed):
            ctx.fail(index, Sampler.PULL_RETREAT)
            return None
    retreat = arm.motion(ctx, q_hold, TUCKED_ARM, None)
    if retreat is None:
        ctx.fail(index, Sampler.ARM_MOTION)
        return None
    world.set_door(door, a0)
    path = base.base_path(ctx, start_base, at, None, index)
    if path is None:
        return None
    segments = [
        Segment(kind="base", action=index, base=path, arm=[TUCKED_ARM]),
        Segment(kind="arm", action=index, base=[at], arm=motion),
        Segment(kind="approach", action=index, base=[at], arm=line),
        Segment(
            kind="pull",
            action=index,
            base=arc_base,
            arm=[q_hold],
            door=door,
            door_angles=arc_angles,
            grasped_handle=door,
        ),
        Segment(kind="retreat", action=index, base=back, arm=[q_hold], grasped_handle=door),
        Segment(kind="arm", action=index, base=[back[-1]], arm=retreat),
    ]
    binding = Binding(action=index, text=str(action), base=back[-1], door_angle=a1)
    return Step(binding, segments, None)


def _arc(ctx: Context, door: str, a0: float, a1: float, at, pos, approach):
    """Base poses and door angles from a0 to a1, the base keeping its pose relative to the
    handle; steps within MAX_DOOR_STEP, MAX_BASE_STEP and MAX_BASE_TURN."""
    heading0 = math.atan2(approach[1], approach[0])
    offset0 = np.array(at[:2]) - np.array(pos[:2])
    steps = max(1, math.ceil((a1 - a0) / MAX_DOOR_STEP))
    while True:
        bases, angles = [at], [a0]
        for t in range(1, steps + 1):
            angle = a0 + (a1 - a0) * t / steps
            p, _, d = handle(ctx, door, angle)
            turn = math.atan2(d[1], d[0]) - heading0
            c, s = math.cos(turn), math.sin(turn)
            xy = np.array(p[:2]) + np.array(
                [c * offset0[0] - s * offset0[1], s * offset0[0] + c * offset0[1]]
            )
            yaw = float(math.remainder(at[2] + turn, 2 * math.pi))
            bases.append((float(xy[0]), float(xy[1]), yaw))
            angles.append(angle)
        worst = max(
            max(
                math.dist(u[:2], v[:2]) / MAX_BASE_STEP,
                abs(math.remainder(v[2] - u[2], 2 * math.pi)) / MAX_BASE_TURN,
            )
            for u, v in itertools.pairwise(bases)
        )
        if worst <= 1.0:
            return bases, angles
        steps = math.ceil(steps * worst * 1.05)


def _door_blocked(ctx: Context, door: str) -> bool:
    """Whether the door, where it stands now, pushes into anything but the robot (the robot
    is checked by the caller): other bodies, and the other doors of its own body
    (`World.door_hits`); the first part it meets is blamed."""
    hit = next(ctx.world.door_hits(door, BLOCKING_DEPTH), None)
    if hit is not None:
        ctx.checker.blame(hit)
    return hit is not None
