"""Collision checks for the robot, and for what it holds, against the world.

Contacts that a step is allowed to make (fingers on the grasped item or on a door
handle) are named by the caller.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

from shared.world import World
from shared.world.robot import HAND_LINKS, MOUNT_LINKS
from shared.world.world import COLLISION_TOLERANCE as WORLD_TOLERANCE

# Stricter than the world's (and the validator's) 1 mm: a trajectory the refiner accepts
# right at the threshold could be refused on replay after tiny pose differences (the held
# item's transform is recomputed there). Half of it keeps a margin.
COLLISION_TOLERANCE = WORLD_TOLERANCE / 2

# Arm link pairs that can meet within the joint limits (link indices, from shared.world.robot:
# 1-7 panda_link1-7, 9 the hand, 10-11 the fingers). Found as
# MoveIt's setup assistant does: of all pairs that are not neighbours, these are the ones
# seen in collision over 30,000 random configurations; the others never were (tests
# re-check a sample).
SELF_PAIRS = tuple(
    (a + 1, b + 1)
    for a, b in (
        (0, 4), (0, 5), (0, 6), (0, 8), (0, 9), (0, 10),
        (1, 4), (1, 5), (1, 6), (1, 8), (1, 9), (1, 10),
        (4, 8), (4, 9), (4, 10),
    )
)  # fmt: skip


@dataclass
class Attachment:
    """An item held in the hand: its pose relative to the grasp frame."""

    body: str
    grasp_to_body: tuple[tuple[float, float, float], tuple[float, float, float, float]]


@dataclass
class CollisionChecker:
    world: World
    seen: dict[str, int] = field(default_factory=dict)  # colliding parts, for failure reports

    def place_attached(self, attachment: Attachment | None) -> None:
        if attachment is None:
            return
        from services.planner.refinement.kinematics import grasp_frame

        c = self.world.client
        position, orientation = grasp_frame(self.world)
        pos, quat = c.multiplyTransforms(position, orientation, *attachment.grasp_to_body)
        c.resetBasePositionAndOrientation(self.world.body_ids[attachment.body], pos, quat)

    def robot_collisions(
        self, attachment: Attachment | None = None, allowed: frozenset[str] = frozenset()
    ) -> list[str]:
        """Every part the robot (or its held item) penetrates; empty when the step is valid."""
        hits = sorted(set(self._hits(attachment, allowed)))
        for name in hits:
            self.seen[name] = self.seen.get(name, 0) + 1
        return hits

    def free(
        self,
        attachment: Attachment | None = None,
        allowed: frozenset[str] = frozenset(),
        base_moved: bool = True,
    ) -> bool:
        """Whether the step is valid; stops at the first collision (the motion planner's hot
        path). An arm motion passes `base_moved=False`: the platform stands where it was
        checked already, and its checks against the world are the costliest."""
        hit = next(self._hits(attachment, allowed, base_moved), None)
        if hit is not None:
            self.seen[hit] = self.seen.get(hit, 0) + 1
        return hit is None

    def _hits(
        self, attachment: Attachment | None, allowed: frozenset[str], base_moved: bool = True
    ) -> Iterator[str]:
        """Colliding parts, lazily: the world first, then the held item, then the robot itself.

        Distance queries, not contact points: PyBullet computes no contacts between two
        static bodies, and the base platform, the items and the furniture all are.
        """
        world, c = self.world, self.world.client
        self.place_attached(attachment)
        arm, base = world.robot.arm_id, world.robot.base_id
        held = world.body_ids[attachment.body] if attachment else None
        parts = (arm, base) if base_moved else (arm,)
        for body_id in world.body_ids.values():
            for robot_part in parts:
                for point in c.getClosestPoints(robot_part, body_id, distance=0.0):
                    if point[8] >= -COLLISION_TOLERANCE:
                        continue
                    name = world.part(body_id, point[4]).name
                    in_hand = robot_part == arm and point[3] in HAND_LINKS
                    if not (in_hand and (body_id == held or name in allowed)):
                        yield name
            if held is not None and body_id != held:
                for point in c.getClosestPoints(held, body_id, distance=0.0):
                    if point[8] < -COLLISION_TOLERANCE:
                        yield world.part(body_id, point[4]).name
        if held is not None:
            for point in c.getClosestPoints(held, base, distance=0.0):
                if point[8] < -COLLISION_TOLERANCE:
                    yield "robot-base"
        for point in c.getClosestPoints(arm, base, distance=0.0):
            if point[8] < -COLLISION_TOLERANCE and point[3] not in MOUNT_LINKS:
                yield "robot-base"
        for a, b in SELF_PAIRS:
            if any(p[8] < -COLLISION_TOLERANCE for p in c.getClosestPoints(arm, arm, 0.0, a, b)):
                yield "robot"
