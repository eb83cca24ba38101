"""A third necessary condition checked before any sampling: an item a plan picks up can be
held in some way the fingers close on, for what the plan does with it next.

The grasp sampler holds an item that goes into a space next, or comes out of one, by
nearly level side grasps only (kept through the place, so that the hand enters the space
through its front). A wide item standing across the way the hand comes then offers no
grasp at all: every draw fails for width, for as long as the budget lasts. Before the
search, each pick of an item where the scene put it is checked with the sampler's own
rule (`grasp.some_grasp_fits`); where none could fit, the plan fails at once, naming the
item. A plan that sets the item down somewhere else first (a regrasp: the place after it
is not into a space) is a different pick, and a pick of an item an earlier place moved is
left to the samplers: where it stands is not known before sampling.
"""

from __future__ import annotations

from services.planner.refinement.grasp import fronted, next_region, open_top, some_grasp_fits
from services.planner.refinement.opening import Shut, passages
from shared.schemas import Action
from shared.schemas.outcome import Sampler
from shared.world import World


def unfitting_pick(world: World, actions: list[Action]) -> Shut | None:
    """The first pick of an item that no grasp could hold for its next place, or None."""
    scene = world.scene
    for step in passages(world, actions):
        if step.placing:
            continue
        region = next_region(scene, actions, step.item, step.index)
        into, above = fronted(scene, region), region is not None and open_top(scene, region)
        if not some_grasp_fits(scene, step.item, world.pose(step.item), step.region, into, above):
            return Shut(step.index, [step.item], Sampler.GRASP_WIDTH)
    return None
