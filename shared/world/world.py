"""The World: a Scene built in its own PyBullet client, with state save/restore.

There is no global physics client: every World owns one, so several can live side by side
(one per worker thread, one for the validator). Physics is never stepped: bodies are
kinematic, placed and queried. A World may leave the robot out (the renderer's: the robot
is no planning object and must not appear in what the model sees).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

from shared.schemas.geometry import Pose
from shared.schemas.scene import Body, Scene
from shared.world import bullet
from shared.world.bullet import pb
from shared.world.hand import FloatingHand
from shared.world.robot import Robot

# Penetration deeper than this is a collision; resting contact (distance ~0) is not.
COLLISION_TOLERANCE = 1e-3


@dataclass(frozen=True)
class WorldState:
    """Everything that changes while planning: movable poses, door angles, robot config
    (None in a World without the robot)."""

    poses: dict[str, Pose]
    doors: dict[str, float]
    robot_base: tuple[float, float, float] | None = None
    robot_arm: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Part:
    """A collision part: a whole body (link None) or one link of it (doors)."""

    body: str
    link: str | None = None

    @property
    def name(self) -> str:
        return self.body if self.link is None else f"{self.body}::{self.link}"


NO_ROBOT = "this World was built without the robot (with_robot=False)"


class NoRobot(RuntimeError):
    """The World was built without the robot (`with_robot=False`)."""


@dataclass
class World:
    """The scene's bodies, and the robot unless `with_robot=False`: then `robot` raises
    NoRobot, and `state`, `restore` and `collisions` cover the bodies alone.

    `client`: a client already connected, for a caller that must prepare it before any
    body exists (a renderer plugin draws only shapes created after it loads). The World
    owns it from then on and disconnects it on `close`; None connects a new one.

    `visuals=False`: the robot and its hand without their visual meshes, for a World that
    is never drawn (refinement, the validator, scene generation): collision is the same,
    and the robot loads in a sixth of the time.
    """

    scene: Scene
    gui: bool = False
    with_robot: bool = True
    client: bullet.Client | None = None
    visuals: bool = True
    body_ids: dict[str, int] = field(init=False, default_factory=dict)
    link_indices: dict[tuple[str, str], int] = field(init=False, default_factory=dict)
    _robot: Robot | None = field(init=False, default=None, repr=False)
    _hand: FloatingHand | None = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        if self.client is None:
            self.client = bullet.connect(self.gui)
        for body in self.scene.bodies:
            self.body_ids[body.name] = self._build(body)
        if self.with_robot:
            self._robot = Robot.load(self.client, visuals=self.visuals)
            self._robot.set_base(*self.scene.robot.base)
            if self.scene.robot.arm:
                self._robot.set_arm(self.scene.robot.arm)

    @property
    def robot(self) -> Robot:
        if self._robot is None:
            raise NoRobot(NO_ROBOT)
        return self._robot

    @property
    def hand(self) -> FloatingHand:
        """A free-floating copy of the robot's hand (`hand.py`), loaded on first use and
        parked far below the scene: no body of the scene, so no query of the World sees it."""
        if self._robot is None:
            raise NoRobot(NO_ROBOT)
        if self._hand is None:
            self._hand = FloatingHand.load(self.client, visuals=self.visuals)
        return self._hand

    def _robot_ids(self) -> tuple[int, ...]:
        return self._robot.body_ids if self._robot is not None else ()

    def _build(self, body: Body) -> int:
        c = self.client
        index = {link.name: i for i, link in enumerate(body.links)}
        body_id = c.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=bullet.collision_shape(c, body.shapes),
            baseVisualShapeIndex=bullet.visual_shape(c, body.shapes),
            basePosition=body.pose.position,
            baseOrientation=bullet.quaternion(body.pose.yaw),
            linkMasses=[0.1] * len(body.links),
            linkCollisionShapeIndices=[bullet.collision_shape(c, ln.shapes) for ln in body.links],
            linkVisualShapeIndices=[bullet.visual_shape(c, ln.shapes) for ln in body.links],
            linkPositions=[ln.joint.origin.position for ln in body.links],
            linkOrientations=[bullet.quaternion(ln.joint.origin.yaw) for ln in body.links],
            linkInertialFramePositions=[(0.0, 0.0, 0.0)] * len(body.links),
            linkInertialFrameOrientations=[(0.0, 0.0, 0.0, 1.0)] * len(body.links),
            linkParentIndices=[
                0 if ln.parent is None else index[ln.parent] + 1 for ln in body.links
            ],
            linkJointTypes=[
                pb.JOINT_REVOLUTE if ln.joint.type == "revolute" else pb.JOINT_FIXED
                for ln in body.links
            ],
            linkJointAxis=[ln.joint.axis for ln in body.links],
        )
        c.changeVisualShape(body_id, -1, rgbaColor=body.rgba)
        for i, link in enumerate(body.links):
            c.changeVisualShape(body_id, i, rgbaColor=link.rgba)
            self.link_indices[(body.name, link.name)] = i
            if link.joint.type == "revolute":
                c.resetJointState(body_id, i, link.joint.position)
        return body_id

    # --- lifecycle -------------------------------------------------------------------
    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- bodies and doors ------------------------------------------------------------
    def set_pose(self, body: str, pose: Pose) -> None:
        bullet.place(self.client, self.body_ids[body], pose)

    def pose(self, body: str) -> Pose:
        pos, quat = self.client.getBasePositionAndOrientation(self.body_ids[body])
        return Pose(x=pos[0], y=pos[1], z=pos[2], yaw=bullet.yaw_of(quat))

    def _door(self, door: str) -> tuple[int, int]:
        body, _, link = door.partition("::")
        return self.body_ids[body], self.link_indices[(body, link)]

    def set_door(self, door: str, angle: float) -> None:
        self.client.resetJointState(*self._door(door), angle)

    def door_angle(self, door: str) -> float:
        return self.client.getJointState(*self._door(door))[0]

    def door_hits(self, door: str, depth: float = COLLISION_TOLERANCE) -> Iterator[str]:
        """The parts the door, at its angle now, penetrates deeper than `depth`, lazily
        (a part once per contact point): other bodies (not the robot), then the other doors
        of its own body (its carcass is what it hinges on)."""
        body_id, link = self._door(door)
        body, _, name = door.partition("::")
        others: list[tuple[int, dict]] = [(b, {}) for b in self.body_ids.values() if b != body_id]
        others += [
            (body_id, {"linkIndexB": self.link_indices[(body, other.name)]})
            for other in self.scene.body(body).doors
            if other.name != name
        ]
        for other, which in others:
            for point in self.client.getClosestPoints(
                body_id, other, 0.0, linkIndexA=link, **which
            ):
                if point[8] < -depth:
                    yield self.part(other, point[4]).name

    # --- state -----------------------------------------------------------------------
    def state(self) -> WorldState:
        return WorldState(
            poses={name: self.pose(name) for name in self.scene.movable_names()},
            doors={door: self.door_angle(door) for door in self.scene.door_names()},
            robot_base=self._robot.base() if self._robot is not None else None,
            robot_arm=self._robot.arm() if self._robot is not None else None,
        )

    def restore(self, state: WorldState) -> None:
        for name, pose in state.poses.items():
            self.set_pose(name, pose)
        for door, angle in state.doors.items():
            self.set_door(door, angle)
        if self._robot is not None and state.robot_base is not None:
            self._robot.set_base(*state.robot_base)
            self._robot.set_arm(state.robot_arm)

    def snapshot(self) -> int:
        """An exact copy of every pose and joint now, kept in the physics client until
        `drop`ped (`state` and `restore` round a pose through its yaw; this does not). A
        snapshot holds the bodies there are, so the hand, loaded on first use, is loaded
        first: a later first use would leave the snapshot nothing to restore into."""
        if self._robot is not None:
            self.hand  # noqa: B018 (loaded, not used)
        return self.client.saveState()

    def back_to(self, snapshot: int) -> None:
        """Put every pose and joint back as they were at `snapshot`, exactly."""
        self.client.restoreState(stateId=snapshot)

    def drop(self, snapshot: int) -> None:
        self.client.removeState(snapshot)

    @contextmanager
    def saved(self) -> Iterator[WorldState]:
        """Restore the world to its current state on exit, whatever happened inside."""
        state = self.state()
        try:
            yield state
        finally:
            self.restore(state)

    # --- collisions ------------------------------------------------------------------
    def part(self, body_id: int, link_index: int) -> Part:
        """Name the part hit by a contact: doors are parts of their own; the robot is `robot`."""
        if body_id in self._robot_ids():
            return Part("robot")
        name = next(n for n, i in self.body_ids.items() if i == body_id)
        for (body, link), index in self.link_indices.items():
            if body == name and index == link_index and self.scene.body(body).links[index].is_door:
                return Part(body, link)
        return Part(name)

    def collisions(self) -> list[tuple[str, str]]:
        """Every pair of distinct bodies (doors named on their own) that interpenetrate."""
        robot_ids = self._robot_ids()
        ids, robot = [*self.body_ids.values(), *robot_ids], set(robot_ids)
        pairs: set[tuple[str, str]] = set()
        for i, a in enumerate(ids):
            for b in ids[i + 1 :]:
                if a in robot and b in robot:
                    continue  # the arm rests on its platform by construction
                for point in self.client.getClosestPoints(a, b, distance=0.0):
                    if point[8] < -COLLISION_TOLERANCE:
                        pair = sorted((self.part(a, point[3]).name, self.part(b, point[4]).name))
                        pairs.add((pair[0], pair[1]))
        return sorted(pairs)
