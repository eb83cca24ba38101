"""The robot model: a Franka Panda arm on a holonomic mobile base (x, y, yaw).

pybullet_data ships no PR2; the Panda is the best-modelled arm it has. The base is a box
platform that carries the arm at `MOUNT_HEIGHT`; base poses are set directly (the base is
holonomic), arm motions are planned by the refinement layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet_data

from shared.schemas.geometry import Box, Pose
from shared.world import bullet

MOUNT_HEIGHT = 0.62
BASE_HALF_EXTENTS = (0.25, 0.22, MOUNT_HEIGHT / 2)
ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
TUCKED_ARM = (0.0, -1.2, 0.0, -2.6, 0.0, 1.5, 0.785)
FINGER_OPEN = 0.04


@dataclass
class Robot:
    """The robot's bodies in one PyBullet client: the base platform and the arm."""

    client: object
    base_id: int
    arm_id: int

    @classmethod
    def load(cls, client) -> Robot:
        shapes = [Box(half_extents=BASE_HALF_EXTENTS, pose=Pose(z=MOUNT_HEIGHT / 2))]
        base_id = client.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=bullet.collision_shape(client, shapes),
            baseVisualShapeIndex=bullet.visual_shape(client, shapes),
        )
        client.changeVisualShape(base_id, -1, rgbaColor=(0.25, 0.25, 0.3, 1.0))
        arm_id = client.loadURDF(
            f"{pybullet_data.getDataPath()}/franka_panda/panda.urdf",
            useFixedBase=True,
            flags=client.URDF_USE_SELF_COLLISION | client.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
        )
        robot = cls(client=client, base_id=base_id, arm_id=arm_id)
        for joint in FINGER_JOINTS:
            client.resetJointState(arm_id, joint, FINGER_OPEN)
        return robot

    @property
    def body_ids(self) -> tuple[int, int]:
        return (self.base_id, self.arm_id)

    def set_base(self, x: float, y: float, yaw: float) -> None:
        bullet.place(self.client, self.base_id, Pose(x=x, y=y, yaw=yaw))
        # The arm sits at the platform's front-centre, facing forward.
        bullet.place(self.client, self.arm_id, Pose(x=x, y=y, z=MOUNT_HEIGHT, yaw=yaw))

    def base(self) -> tuple[float, float, float]:
        pos, quat = self.client.getBasePositionAndOrientation(self.base_id)
        return (pos[0], pos[1], bullet.yaw_of(quat))

    def set_arm(self, q: tuple[float, ...] | list[float]) -> None:
        for joint, value in zip(ARM_JOINTS, q, strict=True):
            self.client.resetJointState(self.arm_id, joint, value)

    def arm(self) -> tuple[float, ...]:
        return tuple(self.client.getJointState(self.arm_id, j)[0] for j in ARM_JOINTS)


def base_footprint_radius() -> float:
    """Radius of a circle around the base centre that contains the platform."""
    return math.hypot(BASE_HALF_EXTENTS[0], BASE_HALF_EXTENTS[1])
