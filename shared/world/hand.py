"""A free-floating copy of the robot's hand: the Panda's hand and open fingers, with the
same collision meshes, placed by its grasp frame alone.

Where the hand must be at a grasp, or along a straight approach to it, is known before any
inverse kinematics is solved: a hand that meets something there meets it whatever arm
carries it. The refiner asks this copy first, and solves IK only for hands that fit.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import pybullet_data

from shared.world.robot import FINGER_OPEN, written_model

# From pybullet_data's panda.urdf: the fingers' joints and the grasp target, in the hand's
# frame (the grasp target is the composed model's GRASP_LINK).
FINGER_BASE = 0.0584
GRASP_OFFSET = 0.105
PARKED = (0.0, 0.0, -100.0)  # where the hand waits, far below every scene


@functools.cache
def hand_model_path() -> Path:
    """The hand's URDF, written once per machine into the temp directory, named by a hash
    of its text. Its base link's frame is the hand's own (no inertial offset), so placing
    the base places the meshes as the arm's hand link carries them."""
    meshes = Path(pybullet_data.getDataPath()) / "franka_panda" / "meshes" / "collision"
    inertial = (
        '<inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'
    )

    def link(name: str, mesh: str, yaw: float = 0.0) -> str:
        return (
            f'<link name="{name}">{inertial}<collision><origin xyz="0 0 0" rpy="0 0 {yaw}"/>'
            f'<geometry><mesh filename="{meshes / mesh}"/></geometry></collision></link>\n'
        )

    def finger(name: str, side: float) -> str:
        return (
            f'<joint name="{name}_joint" type="fixed"><parent link="hand"/>'
            f'<child link="{name}"/>'
            f'<origin xyz="0 {side * FINGER_OPEN} {FINGER_BASE}" rpy="0 0 0"/></joint>\n'
        )

    text = (
        '<?xml version="1.0"?>\n<robot name="floating_hand">\n'
        + link("hand", "hand.obj")
        + link("left_finger", "finger.obj")
        + link("right_finger", "finger.obj", yaw=3.14159265359)
        + finger("left_finger", 1.0)
        + finger("right_finger", -1.0)
        + "</robot>\n"
    )
    return written_model("pigi-floating-hand", text)


@dataclass
class FloatingHand:
    """The hand's body in one PyBullet client, parked far below the scene between checks."""

    client: object
    body: int

    @classmethod
    def load(cls, client, visuals: bool = True) -> FloatingHand:
        flags = 0 if visuals else client.URDF_IGNORE_VISUAL_SHAPES
        body = client.loadURDF(
            str(hand_model_path()), basePosition=PARKED, useFixedBase=True, flags=flags
        )
        return cls(client=client, body=body)

    def place(self, grasp_position, grasp_orientation) -> None:
        """Put the hand where the arm's grasp frame at this pose would carry it."""
        c = self.client
        pos, quat = c.multiplyTransforms(
            grasp_position, grasp_orientation, (0.0, 0.0, -GRASP_OFFSET), (0.0, 0.0, 0.0, 1.0)
        )
        c.resetBasePositionAndOrientation(self.body, pos, quat)

    def park(self) -> None:
        self.client.resetBasePositionAndOrientation(self.body, PARKED, (0.0, 0.0, 0.0, 1.0))

    def grasp_frame(self):
        """The grasp frame the hand stands at (position, orientation)."""
        c = self.client
        pos, quat = c.getBasePositionAndOrientation(self.body)
        return c.multiplyTransforms(pos, quat, (0.0, 0.0, GRASP_OFFSET), (0.0, 0.0, 0.0, 1.0))
