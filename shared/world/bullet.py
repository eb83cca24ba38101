"""Translating schema geometry into PyBullet shapes, for one client."""

from __future__ import annotations

import os

from shared.world.quiet import quiet_stdout

with quiet_stdout():
    import pybullet as pb
    from pybullet_utils.bullet_client import BulletClient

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


def connect(gui: bool = False) -> BulletClient:
    """A new physics client of its own: GUI when asked and a display exists, else DIRECT."""
    mode = pb.GUI if gui and os.environ.get("DISPLAY") else pb.DIRECT
    with quiet_stdout():
        return BulletClient(connection_mode=mode)
