"""A necessary condition checked before any sampling, after the opening check: each pick
from a storage space has a grasp the pick sampler could draw whose hand fits.

The opening check sweeps a bar thinner than any item through the front; a pick needs the
hand itself there, its open fingers round the item. Before the search, each pick from a
space (a fridge's, a cabinet's) is tried with the free hand (`World.hand`) at as many
grasps as refinement's budget lets the pick draw (`budget.attempts` draws of
`GRASP_DRAWS`), drawn as the pick draws them but from the precheck's own stream: at the
grasp and along its straight line out of the front. Only what the plan has left as it was
counts: a door the plan pulls before the pick, wherever its pull leaves it, and an item it
moves before, wherever it goes, are left out. When no grasp's hand fits, the plan fails at
once (`Sampler.HAND`), naming what the hands met most, instead of after the pulls before
it are sampled and every grasp is drawn again and again.

It is a necessary condition up to its draws: a pick whose fitting grasps are so rare that
none of as many draws as refinement may make finds one is refused here, where refinement
would most likely have run out too.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

from services.planner.refinement.arm import SPACE_APPROACH, hand_frames, line_targets
from services.planner.refinement.collision import CollisionChecker, Scope, link_boxes
from services.planner.refinement.context import Context
from services.planner.refinement.frames import gripper_orientation
from services.planner.refinement.grasp import (
    fronted,
    grasps,
    placed_from_above,
    placed_into_space,
)
from services.planner.refinement.opening import Passage, Shut, passages
from shared.schemas.outcome import Sampler

NAMED = 3  # parts named in a refusal: those the hands met most


def blocked_hand(ctx: Context) -> Shut | None:
    """The first pick from a storage space at which no drawn grasp's hand fits, or None.
    The world stands as the plan starts."""
    world = ctx.world
    for step in passages(world, list(ctx.actions)):
        if step.placing or not fronted(world.scene, step.region):
            continue
        # Its own draws and its own counts: the search's stream and report stay as they were.
        check = replace(ctx, rng=ctx.check_rng, failures=Counter(), checker=CollisionChecker(world))
        if not _some_hand_fits(check, step):
            seen = Counter(check.checker.seen).most_common(NAMED)
            return Shut(step.index, [name for name, _ in seen], Sampler.HAND)
    return None


def _some_hand_fits(ctx: Context, step: Passage) -> bool:
    world, c = ctx.world, ctx.world.client
    moved = step.picked - {step.item}  # the item itself stays: the fingers may not touch it
    bodies = tuple(i for name, i in world.body_ids.items() if name not in moved)
    scope = Scope(bodies, {i: link_boxes(c, i) for i in bodies})
    pose = world.pose(step.item)
    into = placed_into_space(ctx, step.item, step.index)
    above = placed_from_above(ctx, step.item, step.index)
    for _ in range(ctx.budget.attempts):
        for grasp in grasps(ctx, step.item, step.index, into, above):
            position = grasp.centre(pose.x, pose.y, pose.z)
            quat = gripper_orientation(grasp.approach, grasp.opening)
            targets = line_targets(position, grasp.approach, SPACE_APPROACH)
            if ctx.checker.hand_free(hand_frames(quat, targets), None, step.pulled, scope):
                return True
    return False
