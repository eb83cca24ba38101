"""The validator: an independent referee that replays a Solution in a fresh World.

It shares no code with refinement's checks. Every waypoint is collision-free (allowed
contacts: the hand with the item it holds or the door handle it grasps) and within the
joint limits (arm, torso, doors); consecutive waypoints of a segment are at most one
step apart (`shared.schemas.solution`'s MAX_*_STEP), so nothing sweeps unchecked between
them; consecutive segments join up; grasps and door states stay consistent from step to
step; and the goal literals hold at the end.

`Replay(solution).steps()` is the replay itself, a waypoint at a time: it poses the
World at each waypoint, checks it and yields where it is (a `Step`), raising Violation at
the first thing wrong. `validate` runs it to the end; the renderer's animated replay
(services/renderer/replay.py) draws the World at the steps it keeps, so what it shows is
what was checked.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from shared.domain.relations import holds
from shared.schemas import Pose
from shared.schemas.solution import (
    MAX_ARM_STEP,
    MAX_BASE_STEP,
    MAX_BASE_TURN,
    MAX_DOOR_STEP,
    Segment,
    Solution,
)
from shared.world import World
from shared.world.robot import ARM_JOINTS, FINGER_OPEN, GRASP_LINK, MOUNT_LINKS
from shared.world.robot import FINGER_JOINTS as FINGERS
from shared.world.robot import HAND_LINKS as HAND

PENETRATION = 1e-3
JOIN_TOLERANCE = 1e-3
STEP_SLACK = 1e-6  # rounding in the refiner's interpolation
LIMIT_SLACK = 1e-6
GRASP_REACH = 0.06  # the grasp frame must be this close to what it picks up
# Open fingers stand FINGER_OPEN either side of the grasp centre: a handle between them is
# at most that far from each. (3 cm was too tight: the fingers sit 2.7 cm from a handle held
# dead centre, and IK is accepted within 5 mm of its target.)
HANDLE_REACH = FINGER_OPEN


# The arm's link pairs that can touch: panda_link1 on (link0 rides the torso), three links
# apart or more, not both of the hand (its links are one rigid piece with the fingers).
SELF_PAIRS = tuple(
    (la, lb)
    for la in range(1, GRASP_LINK)
    for lb in range(la + 3, GRASP_LINK + 1)
    if not {la, lb} <= HAND
)


_FIRST, _SECOND = (np.array(side) for side in zip(*SELF_PAIRS, strict=True))


def _meeting_pairs(client, arm: int) -> list[tuple[int, int]]:
    """The pairs of SELF_PAIRS whose links' boxes overlap as the arm stands."""
    boxes = np.array([client.getAABB(arm, link) for link in range(GRASP_LINK + 1)])
    lower, upper = boxes[:, 0], boxes[:, 1]
    meet = np.all((lower[_FIRST] <= upper[_SECOND]) & (lower[_SECOND] <= upper[_FIRST]), axis=1)
    return [SELF_PAIRS[i] for i in np.flatnonzero(meet)]


class Violation(Exception):
    """The first thing wrong with a solution, said in one line."""


@dataclass
class _Held:
    body: str
    transform: tuple  # the item's pose in the grasp frame


@dataclass(frozen=True)
class Step:
    """Where a replay is: waypoint `waypoint` of segment `segment` (of plan action
    `action`), the `index`-th waypoint of the whole solution (from 0)."""

    index: int
    segment: int
    waypoint: int
    action: int


class Replay:
    """A Solution replayed in a fresh World of its own (with the robot); close it, or use
    it as a context manager. `world` is posed as the replay goes; `at` is the step being
    checked (None before the first waypoint). `visuals`: the robot's meshes for drawing
    (the animated replay); checking alone needs none."""

    def __init__(self, solution: Solution, visuals: bool = False) -> None:
        self.solution = solution
        self.scene = solution.problem.scene
        self.world = World(self.scene, visuals=visuals)
        self.c = self.world.client
        self.arm = self.world.robot.arm_id
        self.base = self.world.robot.base_id
        self.held: _Held | None = None
        self.released: str | None = None  # the hand may still touch it while backing off
        self.doors = {d: self.world.door_angle(d) for d in self.scene.door_names()}
        self.door_limits = {
            f"{body.name}::{link.name}": (link.joint.lower, link.joint.upper)
            for body in self.scene.bodies
            for link in body.links
            if link.is_door
        }
        # Doors of one body can meet (French doors): a body's own links are no other body.
        self.door_pairs = [
            (
                self.world.body_ids[body.name],
                self.world.link_indices[(body.name, a.name)],
                self.world.link_indices[(body.name, b.name)],
            )
            for body in self.scene.bodies
            for i, a in enumerate(body.doors)
            for b in body.doors[i + 1 :]
        ]
        info = [self.c.getJointInfo(self.arm, j) for j in ARM_JOINTS]
        self.arm_limits = [(i[8], i[9]) for i in info]
        self.last: tuple | None = (self.scene.robot.base, None)
        self.at: Step | None = None
        self.arm_q: tuple | None = None  # the arm joints posed last
        self.arm_clear: tuple | None = None  # the last arm joints found clear of the robot

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Replay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- geometry -----------------------------------------------------------------------
    def _hand(self):
        state = self.c.getLinkState(self.arm, GRASP_LINK, computeForwardKinematics=True)
        return state[4], state[5]

    def _set(self, base, arm, door: str | None, angle: float | None) -> None:
        self.world.robot.set_base(*base)
        self.world.robot.set_arm(arm)
        self.arm_q = tuple(arm)
        if door is not None and angle is not None:
            self.world.set_door(door, angle)
        if self.held is not None:
            pos, quat = self.c.multiplyTransforms(*self._hand(), *self.held.transform)
            self.c.resetBasePositionAndOrientation(self.world.body_ids[self.held.body], pos, quat)

    def _name(self, body_id: int, link: int) -> str:
        if body_id in (self.arm, self.base):
            return "robot"
        return self.world.part(body_id, link).name

    def _moving(self, segment: Segment) -> frozenset[int]:
        """The bodies a segment moves from one waypoint to the next: the robot, the item
        in its hand and the body whose door it swings. Nothing else moves within it."""
        moving = {self.base, self.arm}
        if self.held is not None:
            moving.add(self.world.body_ids[self.held.body])
        if segment.door is not None and segment.door_angles:
            moving.add(self.world.body_ids[segment.door.partition("::")[0]])
        return frozenset(moving)

    def _contacts(self, handle: str | None, moving: frozenset[int] | None = None) -> list[str]:
        """What touches what it may not. Only pairs with a body in `moving` (None: every
        pair): a pair of bodies that stood still since the last check touches as it did."""
        ids = [*self.world.body_ids.values(), self.base, self.arm]
        held = self.world.body_ids[self.held.body] if self.held else None
        bad: list[str] = []
        for i, a in enumerate(ids):
            for b in ids[i + 1 :]:
                if {a, b} == {self.base, self.arm}:
                    continue
                if moving is not None and a not in moving and b not in moving:
                    continue
                for p in self.c.getClosestPoints(a, b, distance=0.0):
                    if p[8] >= -PENETRATION:
                        continue
                    if self._allowed(p, held, handle):
                        continue
                    bad.append(f"{self._name(a, p[3])} with {self._name(b, p[4])}")
        for body, a, b in self.door_pairs:
            if moving is not None and body not in moving:
                continue
            if any(p[8] < -PENETRATION for p in self.c.getClosestPoints(body, body, 0.0, a, b)):
                bad.append(f"{self._name(body, a)} with {self._name(body, b)}")
        bad += self._robot_itself(every=moving is None)
        return bad

    def _robot_itself(self, every: bool = False) -> list[str]:
        """The arm against itself and against its base. Where the arm's links stand relative
        to each other and to the base is the arm's joints alone (the arm rides the base;
        the fingers stay open), so joints already found clear are not checked again; and
        two links whose boxes are apart (PyBullet's boxes are never smaller than the
        shapes) do not touch. `every`: every pair, as if nothing had been checked."""
        if not every and self.arm_q is not None and self.arm_q == self.arm_clear:
            return []
        pairs = SELF_PAIRS if every else _meeting_pairs(self.c, self.arm)
        bad: list[str] = []
        for la, lb in pairs:
            points = self.c.getClosestPoints(self.arm, self.arm, 0.0, la, lb)
            if any(p[8] < -PENETRATION for p in points):
                bad.append(f"robot self-collision (links {la}, {lb})")
        for p in self.c.getClosestPoints(self.arm, self.base, distance=0.0):
            if p[8] < -PENETRATION and p[3] not in MOUNT_LINKS:
                bad.append("robot arm with its base")
        if not bad:
            self.arm_clear = self.arm_q
        return bad

    def _allowed(self, p, held: int | None, handle: str | None) -> bool:
        a, b, la, lb = p[1], p[2], p[3], p[4]
        if self.arm not in (a, b):
            return False
        other, link, arm_link = (b, lb, la) if a == self.arm else (a, la, lb)
        if arm_link not in HAND:
            return False
        if other == held:
            return True
        if self.released is not None and other == self.world.body_ids[self.released]:
            return True
        return handle is not None and self.world.part(other, link).name == handle

    # --- the replay -----------------------------------------------------------------------
    def run(self) -> None:
        """Replay to the end: quietly if the solution is valid, else raise Violation."""
        for _ in self.steps():
            pass

    def steps(self) -> Iterator[Step]:
        """Pose and check each waypoint in turn, yielding it once checked (the World then
        holds that pose); the end-of-plan checks follow the last one. Raises Violation."""
        if self.solution.plan is None:
            raise Violation("the solution has no plan (the planner did not succeed)")
        index = 0
        for k, segment in enumerate(self.solution.segments):
            where = f"segment {k} ({segment.kind} of action {segment.action})"
            self._join(segment, where)
            self._grasp_state(segment, where)
            moving = self._moving(segment)
            for i in range(len(segment)):
                self.at = Step(index, k, i, segment.action)
                base, arm, angle = segment.waypoint(i)
                at = f"{where}, waypoint {i}"
                if angle is not None and segment.grasped_handle != segment.door:
                    raise Violation(f"{where}: door {segment.door} moves without its handle held")
                self._limits(arm, segment.door, angle, at)
                self._set(base, arm, segment.door, angle)
                if i == 0 and segment.grasped_handle:
                    self._check_handle(segment.grasped_handle, where)
                # Every pair at a segment's first waypoint; after it, what the segment moves.
                bad = self._contacts(segment.grasped_handle, None if i == 0 else moving)
                if bad:
                    raise Violation(f"{at}: collision: {bad[0]}")
                if i > 0:
                    self._step(segment.waypoint(i - 1), (base, arm, angle), at)
                yield self.at
                index += 1
            if segment.door is not None and segment.door_angles:
                self.doors[segment.door] = segment.door_angles[-1]
            self.last = segment.waypoint(len(segment) - 1)[:2]
        self._release_if_done(None, "end")
        self._goal()

    def _limits(self, arm, door: str | None, angle: float | None, where: str) -> None:
        for j, (q, (lo, hi)) in enumerate(zip(arm, self.arm_limits, strict=True)):
            if not lo - LIMIT_SLACK <= q <= hi + LIMIT_SLACK:
                raise Violation(
                    f"{where}: arm joint {j} at {q:.3f} is outside [{lo:.3f}, {hi:.3f}]"
                )
        if door is not None and angle is not None:
            lo, hi = self.door_limits[door]
            if not lo - LIMIT_SLACK <= angle <= hi + LIMIT_SLACK:
                raise Violation(
                    f"{where}: door {door} at {angle:.3f} is outside [{lo:.3f}, {hi:.3f}]"
                )

    def _step(self, a, b, where: str) -> None:
        """Consecutive waypoints at most one step apart: nothing is swept unchecked."""
        (base_a, arm_a, door_a), (base_b, arm_b, door_b) = a, b
        arm_step = max(abs(u - v) for u, v in zip(arm_a, arm_b, strict=True))
        if arm_step > MAX_ARM_STEP + STEP_SLACK:
            raise Violation(
                f"{where}: the arm moves {arm_step:.3f} in one step (at most {MAX_ARM_STEP})"
            )
        move = math.dist(base_a[:2], base_b[:2])
        if move > MAX_BASE_STEP + STEP_SLACK:
            raise Violation(
                f"{where}: the base moves {move:.3f} m in one step (at most {MAX_BASE_STEP})"
            )
        turn = abs(math.remainder(base_b[2] - base_a[2], 2 * math.pi))
        if turn > MAX_BASE_TURN + STEP_SLACK:
            raise Violation(
                f"{where}: the base turns {turn:.3f} rad in one step (at most {MAX_BASE_TURN})"
            )
        if (
            door_a is not None
            and door_b is not None
            and abs(door_b - door_a) > MAX_DOOR_STEP + STEP_SLACK
        ):
            raise Violation(
                f"{where}: the door moves {abs(door_b - door_a):.3f} rad in one step (at most {MAX_DOOR_STEP})"
            )

    def _join(self, segment: Segment, where: str) -> None:
        base, arm, angle = segment.waypoint(0)
        last_base, last_arm = self.last
        if (
            max(
                abs(math.remainder(u - v, 2 * math.pi)) if j == 2 else abs(u - v)
                for j, (u, v) in enumerate(zip(base, last_base, strict=True))
            )
            > JOIN_TOLERANCE
        ):
            raise Violation(f"{where}: base jumps from {last_base} to {base}")
        if (
            last_arm is not None
            and max(abs(u - v) for u, v in zip(arm, last_arm, strict=True)) > JOIN_TOLERANCE
        ):
            raise Violation(f"{where}: arm jumps between segments")
        if (
            segment.door is not None
            and angle is not None
            and abs(angle - self.doors[segment.door]) > JOIN_TOLERANCE
        ):
            raise Violation(
                f"{where}: door {segment.door} starts at {angle:.3f}, "
                f"but was left at {self.doors[segment.door]:.3f}"
            )

    def _grasp_state(self, segment: Segment, where: str) -> None:
        self.released = None
        if segment.held is None:
            self._release_if_done(segment, where)
            return
        if self.held is not None:
            if self.held.body != segment.held:
                raise Violation(f"{where}: holds {segment.held} while holding {self.held.body}")
            return
        base, arm, _ = segment.waypoint(0)
        self._set(base, arm, None, None)
        hand_pos, hand_quat = self._hand()
        body = self.world.body_ids[segment.held]
        pos, quat = self.c.getBasePositionAndOrientation(body)
        if not self._fingers_near(body, -1, GRASP_REACH):
            raise Violation(f"{where}: grasps {segment.held} from too far away")
        inv = self.c.invertTransform(hand_pos, hand_quat)
        self.held = _Held(segment.held, self.c.multiplyTransforms(*inv, pos, quat))

    def _release_if_done(self, segment: Segment | None, where: str) -> None:
        if self.held is None:
            return
        name = self.held.body
        self.held = None
        self.released = name
        pos, quat = self.c.getBasePositionAndOrientation(self.world.body_ids[name])
        roll, pitch, yaw = self.c.getEulerFromQuaternion(quat)
        if max(abs(roll), abs(pitch)) > 0.1:
            raise Violation(f"{where}: {name} is released tilted")
        if not any(holds(self.scene, r, pos) for r in self.scene.regions):
            raise Violation(f"{where}: {name} is released where nothing supports it")
        self.world.set_pose(name, Pose(x=pos[0], y=pos[1], z=pos[2], yaw=yaw))

    def _fingers_near(self, body_id: int, link: int, reach: float) -> bool:
        return all(
            self.c.getClosestPoints(self.arm, body_id, reach, finger, link) for finger in FINGERS
        )

    def _check_handle(self, door: str, where: str) -> None:
        body, _, link = door.partition("::")
        body_id = self.world.body_ids[body]
        index = self.world.link_indices[(body, link)]
        if not self._fingers_near(body_id, index, HANDLE_REACH):
            raise Violation(f"{where}: the hand is not at the handle of {door}")

    def _goal(self) -> None:
        for literal in self.solution.problem.goal:
            item, region_name = literal.args
            position = self.world.pose(item).position
            if not holds(self.scene, self.scene.region(region_name), position):
                raise Violation(f"goal {literal} does not hold at the end")


def validate(solution: Solution) -> None:
    """Return quietly if the solution is valid; raise Violation naming the first problem."""
    with Replay(solution) as replay:
        replay.run()


def verdict(solution: Solution) -> bool | str | None:
    """For reports: None when there is no solution to check, True when it validates, else
    the first violation as a line."""
    if not solution.statistics.success:
        return None
    try:
        validate(solution)
    except Violation as err:
        return str(err)
    return True
