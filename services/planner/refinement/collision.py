"""Collision checks for the robot, and for what it holds, against the world.

One `performCollisionDetection` pass per query, then contacts per robot body; contacts
that a step is allowed to make (fingers on the grasped item or on a door handle) are
named by the caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from shared.world import World
from shared.world.world import COLLISION_TOLERANCE

HAND_LINKS = frozenset({8, 9, 10, 11})  # hand and fingers: may touch what they grasp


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
        """Parts the robot (or its held item) penetrates; empty when the step is valid."""
        world, c = self.world, self.world.client
        self.place_attached(attachment)
        c.performCollisionDetection()
        arm, base = world.robot.arm_id, world.robot.base_id
        held = world.body_ids[attachment.body] if attachment else None
        hits: set[str] = set()
        for point in c.getContactPoints(bodyA=arm):
            if point[8] >= -COLLISION_TOLERANCE:
                continue
            other, link_a, link_b = point[2], point[3], point[4]
            if other == arm:
                if abs(link_a - link_b) > 2 and not ({link_a, link_b} <= HAND_LINKS):
                    hits.add("robot")
                continue
            if other == base:
                if link_a > 0:
                    hits.add("robot-base")
                continue
            name = world.part(other, link_b).name
            if other == held and link_a in HAND_LINKS:
                continue
            if name in allowed and link_a in HAND_LINKS:
                continue
            hits.add(name)
        for point in c.getContactPoints(bodyA=base):
            if point[8] < -COLLISION_TOLERANCE and point[2] != arm:
                hits.add(world.part(point[2], point[4]).name)
        if held is not None:
            for point in c.getContactPoints(bodyA=held):
                if point[8] < -COLLISION_TOLERANCE and point[2] not in (arm,):
                    hits.add(world.part(point[2], point[4]).name)
        for name in hits:
            self.seen[name] = self.seen.get(name, 0) + 1
        return sorted(hits)

    def free(
        self, attachment: Attachment | None = None, allowed: frozenset[str] = frozenset()
    ) -> bool:
        return not self.robot_collisions(attachment, allowed)
