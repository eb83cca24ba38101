"""Collision checks for the robot, and for what it holds, against the world.

Contacts that a step is allowed to make (fingers on the grasped item or on a door
handle) are named by the caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from shared.world import World
from shared.world.world import COLLISION_TOLERANCE

HAND_LINKS = frozenset({8, 9, 10, 11})  # hand and fingers: may touch what they grasp
# Arm link pairs that can meet: not neighbours (within two indices), not both in the hand.
SELF_PAIRS = tuple((a, b) for a in range(11) for b in range(a + 3, 12) if not {a, b} <= HAND_LINKS)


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
        """Parts the robot (or its held item) penetrates; empty when the step is valid.

        Distance queries, not contact points: PyBullet computes no contacts between two
        static bodies, and the base platform, the items and the furniture all are.
        """
        world, c = self.world, self.world.client
        self.place_attached(attachment)
        arm, base = world.robot.arm_id, world.robot.base_id
        held = world.body_ids[attachment.body] if attachment else None
        hits: set[str] = set()
        for body_id in world.body_ids.values():
            for robot_part in (arm, base):
                for point in c.getClosestPoints(robot_part, body_id, distance=0.0):
                    if point[8] >= -COLLISION_TOLERANCE:
                        continue
                    link, robot_link = point[4], point[3]
                    name = world.part(body_id, link).name
                    in_hand = robot_part == arm and robot_link in HAND_LINKS
                    if in_hand and (body_id == held or name in allowed):
                        continue
                    hits.add(name)
            if held is not None and body_id != held:
                for point in c.getClosestPoints(held, body_id, distance=0.0):
                    if point[8] < -COLLISION_TOLERANCE:
                        hits.add(world.part(body_id, point[4]).name)
        if held is not None:
            for point in c.getClosestPoints(held, base, distance=0.0):
                if point[8] < -COLLISION_TOLERANCE:
                    hits.add("robot-base")
        hits.update(self._self_collisions())
        for name in hits:
            self.seen[name] = self.seen.get(name, 0) + 1
        return sorted(hits)

    def _self_collisions(self) -> set[str]:
        c, arm, base = self.world.client, self.world.robot.arm_id, self.world.robot.base_id
        hits: set[str] = set()
        for a, b in SELF_PAIRS:
            if any(p[8] < -COLLISION_TOLERANCE for p in c.getClosestPoints(arm, arm, 0.0, a, b)):
                hits.add("robot")
        for point in c.getClosestPoints(arm, base, distance=0.0):
            if point[8] < -COLLISION_TOLERANCE and point[3] > 0:
                hits.add("robot-base")
        return hits

    def free(
        self, attachment: Attachment | None = None, allowed: frozenset[str] = frozenset()
    ) -> bool:
        return not self.robot_collisions(attachment, allowed)
