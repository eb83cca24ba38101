"""The pick sampler: a grasp, a base pose behind it, the reach, and the lift with the item
in the hand."""

from __future__ import annotations

from services.planner.refinement import arm, base
from services.planner.refinement.collision import Attachment
from services.planner.refinement.context import Context, Step
from services.planner.refinement.frames import gripper_orientation
from services.planner.refinement.grasp import grasps, placed_from_above, placed_into_space
from services.planner.refinement.kinematics import grasp_frame
from shared.domain.relations import locate
from shared.schemas import Action, RegionKind
from shared.schemas.outcome import Sampler
from shared.schemas.solution import Binding, Segment
from shared.world.robot import TUCKED_ARM


def pick(ctx: Context, action: Action, index: int) -> Step | None:
    (obj,) = action.args
    world = ctx.world
    pose = world.pose(obj)
    start_base = world.robot.base()
    region = locate(ctx.scene, obj, pose)
    inside = region is not None and region.kind == RegionKind.SPACE
    distance = arm.SPACE_APPROACH if inside else arm.APPROACH
    into, above = placed_into_space(ctx, obj, index), placed_from_above(ctx, obj, index)
    for grasp in grasps(ctx, obj, index, into, above):
        world.set_pose(obj, pose)  # a failed candidate may have carried it off
        grasp_pos = grasp.centre(pose.x, pose.y, pose.z)
        quat = gripper_orientation(grasp.approach, grasp.opening)
        at = base.base_for(ctx, grasp_pos, grasp.approach, index, None)
        if at is None:
            continue
        # The open fingers come around the item without touching it (the validator's
        # rule too): contact is allowed only once it is held.
        reached = arm.reach(
            ctx, at, grasp_pos, quat, grasp.approach, index, None, frozenset(), distance
        )
        if reached is None:
            continue
        motion, line = reached
        c = world.client
        world.robot.set_arm(line[-1])
        hand_pos, hand_quat = grasp_frame(world)
        body_pos, body_quat = c.getBasePositionAndOrientation(world.body_ids[obj])
        inv = c.invertTransform(hand_pos, hand_quat)
        held = Attachment(obj, c.multiplyTransforms(*inv, body_pos, body_quat))
        lift = arm.retreat(ctx, line, held, index)
        if lift is None:
            continue
        # The base drives up before the grasp: the item stands where it was, not where
        # the last checked arm configuration carried it.
        world.set_pose(obj, pose)
        path = base.base_path(ctx, start_base, at, None, index)
        if path is None:
            continue
        segments = [
            Segment(kind="base", action=index, base=path, arm=[TUCKED_ARM]),
            Segment(kind="arm", action=index, base=[at], arm=motion),
            Segment(kind="approach", action=index, base=[at], arm=line),
            Segment(kind="retreat", action=index, base=[at], arm=list(reversed(line)), held=obj),
            Segment(kind="arm", action=index, base=[at], arm=lift, held=obj),
        ]
        binding = Binding(action=index, text=str(action), base=at, grasp=grasp.name)
        return Step(binding, segments, held)
    ctx.fail(index, Sampler.GRASP)
    return None
