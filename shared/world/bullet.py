"""Translating schema geometry into PyBullet shapes, for one client."""

from __future__ import annotations

import inspect
import os
from functools import partial

from shared.world.quiet import quiet_stdout

with quiet_stdout():
    import pybullet as pb

from shared.schemas.geometry import Box, Capsule, Cylinder, Pose, Shape, Sphere


def quaternion(yaw: float) -> tuple[float, float, float, float]:
    return pb.getQuaternionFromEuler((0.0, 0.0, yaw))


def yaw_of(quat: tuple[float, float, float, float]) -> float:
    return pb.getEulerFromQuaternion(quat)[2]


def _shape_args(shapes: list[Shape]) -> dict[str, list]:
    types, half_extents, radii, lengths, positions, orientations = [], [], [], [], [], []
    for shape in shapes:
        half, radius, length = (0.0, 0.0, 0.0), 0.0, 0.0
        match shape:
            case Box(half_extents=h):
                types.append(pb.GEOM_BOX)
                half = h
            case Cylinder(radius=r, length=ln):
                types.append(pb.GEOM_CYLINDER)
                radius, length = r, ln
            case Capsule(radius=r, length=ln):
                types.append(pb.GEOM_CAPSULE)
                radius, length = r, ln
            case Sphere(radius=r):
                types.append(pb.GEOM_SPHERE)
                radius = r
        half_extents.append(list(half))
        radii.append(radius)
        lengths.append(length)
        positions.append(list(shape.pose.position))
        orientations.append(list(quaternion(shape.pose.yaw)))
    return {
        "shapeTypes": types,
        "halfExtents": half_extents,
        "radii": radii,
        "lengths": lengths,
        "positions": positions,
        "orientations": orientations,
    }


def collision_shape(client, shapes: list[Shape]) -> int:
    """One compound collision shape made of `shapes`, in the link frame."""
    args = _shape_args(shapes)
    return client.createCollisionShapeArray(
        shapeTypes=args["shapeTypes"],
        halfExtents=args["halfExtents"],
        radii=args["radii"],
        lengths=args["lengths"],
        collisionFramePositions=args["positions"],
        collisionFrameOrientations=args["orientations"],
    )


def visual_shape(client, shapes: list[Shape]) -> int:
    """The visual twin of `collision_shape` (coloured later, per link)."""
    args = _shape_args(shapes)
    return client.createVisualShapeArray(
        shapeTypes=args["shapeTypes"],
        halfExtents=args["halfExtents"],
        radii=args["radii"],
        lengths=args["lengths"],
        visualFramePositions=args["positions"],
        visualFrameOrientations=args["orientations"],
    )


def place(client, body_id: int, pose: Pose) -> None:
    client.resetBasePositionAndOrientation(body_id, pose.position, quaternion(pose.yaw))


class Client:
    """One PyBullet physics client: every pybullet function, bound to this client's id.

    Like pybullet_utils' BulletClient, but the functions are bound once, here, instead of
    on every attribute access: collision checking calls them millions of times.
    """

    def __init__(self, mode: int) -> None:
        self._client = pb.connect(mode)
        for name, value in vars(pb).items():
            if name.startswith("_") or name in ("connect", "disconnect"):
                continue
            if inspect.isbuiltin(value):
                setattr(self, name, partial(value, physicsClientId=self._client))
            else:
                setattr(self, name, value)

    @property
    def id(self) -> int:
        return self._client

    def disconnect(self) -> None:
        pb.disconnect(physicsClientId=self._client)


def connect(gui: bool = False) -> Client:
    """A new physics client of its own: GUI when asked and a display exists, else DIRECT."""
    mode = pb.GUI if gui and os.environ.get("DISPLAY") else pb.DIRECT
    with quiet_stdout():
        return Client(mode)
