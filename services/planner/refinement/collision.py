"""Collision checks for the robot, and for what it holds, against the world.

Contacts that a step is allowed to make (fingers on the grasped item or on a door
handle) are named by the caller.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field

from services.planner.refinement.kinematics import grasp_frame
from shared.world import World
from shared.world.robot import HAND_LINKS, MOUNT_LINKS, TORSO_TRAVEL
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


Box = tuple[tuple[float, float, float], tuple[float, float, float]]

# Slack on the reach bound, metres: the fingers' travel and rounding.
REACH_MARGIN = 0.05
# The arm links whose frames stay on the mount's vertical axis: the mount, and the
# shoulder's two joints (the first turns about that axis, the second sits on it).
AXIS_LINKS = (0, 1, 2)


def _corners(aabb) -> Iterator[tuple[float, float, float]]:
    return itertools.product(*zip(*aabb, strict=True))


@dataclass(frozen=True)
class Reach:
    """Where the arm can be from its base pose, whatever its configuration: within `radius`
    of its mount's vertical axis, from the mount frame at the lowest lift up to `height`
    above it (the shoulder at the highest)."""

    radius: float
    height: float

    @classmethod
    def of(cls, world: World) -> Reach:
        """Along the chain each link's frame sits a fixed distance from its parent's (a
        joint turns a frame about its own origin), and each link's geometry lies within its
        box's farthest corner of its frame. The first links' frames stay on the axis (the
        shoulder's, AXIS_LINKS); summed from there the distances bound every pose."""
        c, arm = world.client, world.robot.arm_id
        frames = [c.getLinkState(arm, link)[4] for link in range(c.getNumJoints(arm))]
        chain = dict.fromkeys(AXIS_LINKS, 0.0)
        radius = 0.0
        for link, frame in enumerate(frames):
            if link not in chain:
                parent = c.getJointInfo(arm, link)[16]
                chain[link] = chain[parent] + math.dist(frame, frames[parent])
            extent = max(math.dist(frame, p) for p in _corners(c.getAABB(arm, link)))
            radius = max(radius, chain[link] + extent)
        shoulder = frames[AXIS_LINKS[-1]][2] - frames[0][2]
        return cls(radius + REACH_MARGIN, shoulder + TORSO_TRAVEL[1] - TORSO_TRAVEL[0])


@dataclass(frozen=True)
class Scope:
    """The bodies an arm motion checks, and the link boxes of those that stand still."""

    bodies: tuple[int, ...]
    still: dict[int, list[Box]]


@dataclass
class CollisionChecker:
    world: World
    seen: dict[str, int] = field(default_factory=dict)  # colliding parts, for failure reports
    _reach: Reach | None = None

    def in_reach(self, attachment: Attachment | None = None) -> tuple[int, ...]:
        """The world's bodies the arm (and its held item) could touch from the current base
        pose, in any arm configuration: those whose box comes within `Reach` of the mount's
        axis. The others cannot meet an arm motion, so its checks skip them and give the
        same answers."""
        world, c, arm = self.world, self.world.client, self.world.robot.arm_id
        if self._reach is None:
            self._reach = Reach.of(world)
        reach, radius = self._reach, self._reach.radius
        if attachment is not None:
            grip = self.place_attached(attachment)
            held = hull(link_boxes(c, world.body_ids[attachment.body]))
            radius += max(math.dist(grip, p) for p in _corners(held))
        mount = c.getLinkState(arm, 0)[4]
        low = mount[2] - (c.getJointState(arm, 0)[0] - TORSO_TRAVEL[0])
        span = (low, low + reach.height)
        return tuple(
            body_id
            for body_id in world.body_ids.values()
            if _axis_distance(mount[:2], span, hull(link_boxes(c, body_id))) <= radius
        )

    def scope(self, attachment: Attachment | None = None) -> Scope:
        """What an arm motion from the current base pose checks: the bodies in reach, and
        the link boxes of those that stand still while only the arm moves (all but the
        held item) and of the base."""
        world, c = self.world, self.world.client
        bodies = self.in_reach(attachment)
        held = world.body_ids[attachment.body] if attachment else None
        moving = {held, world.robot.arm_id}
        still = {b: link_boxes(c, b) for b in (*bodies, world.robot.base_id) if b not in moving}
        return Scope(bodies, still)

    def place_attached(self, attachment: Attachment | None) -> tuple[float, float, float] | None:
        """Move the held item to the hand; returns the grasp frame's position (None when
        nothing is held)."""
        if attachment is None:
            return None
        c = self.world.client
        position, orientation = grasp_frame(self.world)
        pos, quat = c.multiplyTransforms(position, orientation, *attachment.grasp_to_body)
        c.resetBasePositionAndOrientation(self.world.body_ids[attachment.body], pos, quat)
        return position

    def blame(self, *names: str) -> None:
        """Count one more collision of each of `names` (a failure report names the parts
        counted most often)."""
        for name in names:
            self.seen[name] = self.seen.get(name, 0) + 1

    def robot_collisions(
        self, attachment: Attachment | None = None, allowed: frozenset[str] = frozenset()
    ) -> list[str]:
        """Every part the robot (or its held item) penetrates; empty when the step is valid."""
        hits = sorted(set(self._hits(attachment, allowed)))
        self.blame(*hits)
        return hits

    def free(
        self,
        attachment: Attachment | None = None,
        allowed: frozenset[str] = frozenset(),
        base_moved: bool = True,
        bodies: Iterable[int] | None = None,
        still: Mapping[int, list[Box]] | None = None,
    ) -> bool:
        """Whether the step is valid; stops at the first collision (the motion planner's hot
        path). An arm motion passes `base_moved=False`: the platform stands where it was
        checked already, and its checks against the world are the costliest. `bodies`
        limits the world's bodies checked (default all): `in_reach` at this base pose.
        `still` holds the link boxes of bodies that have not moved since they were taken
        (`Scope`), so they are not taken again."""
        hit = next(self._hits(attachment, allowed, base_moved, bodies, still), None)
        if hit is not None:
            self.blame(hit)
        return hit is None

    def hand_free(
        self,
        frames: Iterable[tuple[tuple[float, float, float], tuple[float, float, float, float]]],
        attachment: Attachment | None,
        allowed: frozenset[str],
        scope: Scope,
    ) -> bool:
        """Whether the free-floating hand (`World.hand`), and the item it holds, fit at every
        grasp frame of `frames` (position, orientation) in turn, against the bodies of
        `scope`; stops at the first collision, counted as `free` counts it. The rule of the
        arm's hand links in `_hits`: the held item and the `allowed` parts may touch the
        hand. An arm carries its hand to a frame only where this hand fits, so a grasp or an
        approach line refused here needs no inverse kinematics."""
        world, c = self.world, self.world.client
        hand = world.hand
        held = world.body_ids[attachment.body] if attachment else None
        bodies = [b for b in scope.bodies if b != held]
        try:
            for position, orientation in frames:
                hand.place(position, orientation)
                hit = next(self._part_hits(hand.body, allowed, bodies, scope.still), None)
                if hit is None and attachment is not None:
                    pose = c.multiplyTransforms(position, orientation, *attachment.grasp_to_body)
                    c.resetBasePositionAndOrientation(held, *pose)
                    hit = next(self._part_hits(held, frozenset(), bodies, scope.still), None)
                if hit is not None:
                    self.blame(hit)
                    return False
            return True
        finally:
            hand.park()

    def _part_hits(
        self, part: int, allowed: frozenset[str], bodies: list[int], still: Mapping[int, list[Box]]
    ) -> Iterator[str]:
        """The world's parts among `bodies` that the body `part` penetrates, but `allowed`,
        lazily; `still` holds boxes taken already."""
        world, c = self.world, self.world.client
        box = hull(link_boxes(c, part))
        for body_id in bodies:
            if not touches(box, still[body_id] if body_id in still else link_boxes(c, body_id)):
                continue
            for point in c.getClosestPoints(part, body_id, distance=0.0):
                if point[8] < -COLLISION_TOLERANCE:
                    name = world.part(body_id, point[4]).name
                    if name not in allowed:
                        yield name

    def _hits(
        self,
        attachment: Attachment | None,
        allowed: frozenset[str],
        base_moved: bool = True,
        bodies: Iterable[int] | None = None,
        still: Mapping[int, list[Box]] | None = None,
    ) -> Iterator[str]:
        """Colliding parts, lazily: the world first, then the held item, then the robot itself.

        Distance queries, not contact points: PyBullet computes no contacts between two
        static bodies, and the base platform, the items and the furniture all are. A query
        is made only where the two sides' bounding boxes meet (`boxes_meet`); shapes that
        penetrate always have meeting boxes, so the answers are those of querying all.
        """
        world, c = self.world, self.world.client
        self.place_attached(attachment)
        arm, base = world.robot.arm_id, world.robot.base_id
        held = world.body_ids[attachment.body] if attachment else None
        still = still or {}
        held_links = link_boxes(c, held) if held is not None else None

        def boxes(body_id: int) -> list[Box]:
            if body_id == held:
                return held_links  # taken once per check: it moves with the hand
            return still[body_id] if body_id in still else link_boxes(c, body_id)

        arm_links = link_boxes(c, arm)  # index: link + 1
        base_links = boxes(base)
        parts = [(arm, hull(arm_links))]
        if base_moved:
            parts.append((base, hull(base_links)))
        held_box = hull(held_links) if held_links is not None else None
        for body_id in world.body_ids.values() if bodies is None else bodies:
            body_links = boxes(body_id)
            for robot_part, box in parts:
                if not touches(box, body_links):
                    continue
                for point in c.getClosestPoints(robot_part, body_id, distance=0.0):
                    if point[8] >= -COLLISION_TOLERANCE:
                        continue
                    name = world.part(body_id, point[4]).name
                    in_hand = robot_part == arm and point[3] in HAND_LINKS
                    if not (in_hand and (body_id == held or name in allowed)):
                        yield name
            if held_box is not None and body_id != held and touches(held_box, body_links):
                for point in c.getClosestPoints(held, body_id, distance=0.0):
                    if point[8] < -COLLISION_TOLERANCE:
                        yield world.part(body_id, point[4]).name
        if held_box is not None and touches(held_box, base_links):
            for point in c.getClosestPoints(held, base, distance=0.0):
                if point[8] < -COLLISION_TOLERANCE:
                    yield "robot-base"
        # The mount's links rest on the platform: only the other links' boxes say anything.
        if any(
            touches(box, base_links)
            for link, box in enumerate(arm_links, start=-1)
            if link not in MOUNT_LINKS
        ):
            for point in c.getClosestPoints(arm, base, distance=0.0):
                if point[8] < -COLLISION_TOLERANCE and point[3] not in MOUNT_LINKS:
                    yield "robot-base"
        for a, b in SELF_PAIRS:
            if not boxes_meet(arm_links[a + 1], arm_links[b + 1]):
                continue
            if any(p[8] < -COLLISION_TOLERANCE for p in c.getClosestPoints(arm, arm, 0.0, a, b)):
                yield "robot"


def link_boxes(client, body_id: int) -> list[Box]:
    """The bounding box of each of a body's links, the base (-1) first. PyBullet's boxes
    hold the shapes' collision margins, so they are never smaller than the shapes."""
    return [client.getAABB(body_id, link) for link in range(-1, client.getNumJoints(body_id))]


def hull(boxes: list[Box]) -> Box:
    """The box around boxes."""
    return (
        tuple(min(b[0][i] for b in boxes) for i in range(3)),
        tuple(max(b[1][i] for b in boxes) for i in range(3)),
    )


def boxes_meet(a: Box, b: Box) -> bool:
    """Whether two boxes overlap (touching counts)."""
    (a0, a1), (b0, b1) = a, b
    return (
        a0[0] <= b1[0] and b0[0] <= a1[0]
        and a0[1] <= b1[1] and b0[1] <= a1[1]
        and a0[2] <= b1[2] and b0[2] <= a1[2]
    )  # fmt: skip


def touches(box: Box, boxes: list[Box]) -> bool:
    return any(boxes_meet(box, other) for other in boxes)


def _axis_distance(xy, z_range: tuple[float, float], aabb) -> float:
    """Distance from a vertical segment (at `xy`, over `z_range`) to an axis-aligned box."""
    (x0, y0, z0), (x1, y1, z1) = aabb
    dx = max(x0 - xy[0], 0.0, xy[0] - x1)
    dy = max(y0 - xy[1], 0.0, xy[1] - y1)
    dz = max(z0 - z_range[1], 0.0, z_range[0] - z1)
    return math.sqrt(dx * dx + dy * dy + dz * dz)
