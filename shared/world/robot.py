"""The robot model: a Franka Panda arm on a torso lift, on a holonomic mobile base (x, y, yaw).

pybullet_data ships no PR2; the Panda is the best-modelled arm it has. A fixed mount puts
the Panda's dead zone (its hand cannot point level and forward near shoulder height)
right at fridge-shelf height, so, like the PR2, the arm rides a prismatic torso: the
torso lift is the first joint of the arm configuration, planned and solved by IK with
the seven arm joints. The base is a low box platform; base poses are set directly (the
base is holonomic).
"""

from __future__ import annotations

import functools
import hashlib
import math
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pybullet_data

from shared.schemas.geometry import Box, Pose
from shared.world import bullet

PLATFORM_HEIGHT = 0.35
BASE_HALF_EXTENTS = (0.25, 0.22, PLATFORM_HEIGHT / 2)
TORSO_TRAVEL = (0.0, 0.7)  # lift of the arm's mount above the platform, metres
MAST_LENGTH = TORSO_TRAVEL[1] + 0.05
MAST_WIDTH = 0.12
# Joint indices in the composed model: 0 the torso lift, 1-7 the Panda's arm joints, 8-9
# fixed (flange, hand), 10-11 the fingers, 12 the grasp target between the fingertips.
# A link's index is its parent joint's: 0 is panda_link0 (riding the torso), -1 the root.
ARM_JOINTS = tuple(range(8))
FINGER_JOINTS = (10, 11)
HAND_LINKS = frozenset({9, 10, 11, 12})  # hand, fingers, grasp target
GRASP_LINK = 12
MOUNT_LINKS = frozenset({-1, 0, 1})  # links that rest on (and may touch) the platform
TUCKED_ARM = (0.27, 0.0, -1.2, 0.0, -2.6, 0.0, 1.5, 0.785)  # mount 0.62 m up, arm folded
FINGER_OPEN = 0.04
HAND_HALF_WIDTH = 0.11  # the Panda hand's half span across its fingers, with clearance
# The palm's face in the grasp frame (from the hand's collision mesh): PALM_DEPTH behind
# the grasp centre along the approach, PALM_HALF_THICKNESS either side across the fingers.
PALM_DEPTH = 0.038
PALM_HALF_THICKNESS = 0.032


@functools.cache
def model_path() -> Path:
    """The composed URDF (a prismatic torso below pybullet_data's Panda), written once per
    machine into the temp directory, named by a hash of its text."""
    panda_dir = Path(pybullet_data.getDataPath()) / "franka_panda"
    panda = (panda_dir / "panda.urdf").read_text()
    panda = panda.replace('filename="package://', f'filename="{panda_dir}/')
    torso = (
        '<link name="torso_root"><inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>\n'
        '  <joint name="torso_lift" type="prismatic">\n'
        '    <parent link="torso_root"/>\n    <child link="panda_link0"/>\n'
        f'    <origin xyz="0 0 {PLATFORM_HEIGHT}" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>\n'
        f'    <limit lower="{TORSO_TRAVEL[0]}" upper="{TORSO_TRAVEL[1]}" effort="500" velocity="0.3"/>\n'
        "  </joint>\n  "
    )
    text = re.sub(r'(<robot name=")panda("[^>]*>\s*)', rf"\1mobile_panda\2{torso}", panda, count=1)
    # The mast: a column below the arm's mount, down into the platform at any lift, so the
    # base cannot drive the arm's support under a table top.
    mast = (
        f'<collision><origin xyz="0 0 {-MAST_LENGTH / 2}" rpy="0 0 0"/><geometry>'
        f'<box size="{MAST_WIDTH} {MAST_WIDTH} {MAST_LENGTH}"/></geometry></collision>\n    '
    )
    text = text.replace('<link name="panda_link0">', f'<link name="panda_link0">\n    {mast}', 1)
    return written_model("pigi-mobile-panda", text)


def written_model(stem: str, text: str) -> Path:
    """A URDF's text written once per machine into the temp directory, named `stem` and a
    hash of the text."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"{stem}-{digest}.urdf"
    if not path.exists():
        partial = path.with_suffix(f".{digest}.tmp")
        partial.write_text(text)
        partial.replace(path)  # atomic: concurrent workers never read half a file
    return path


@dataclass
class Robot:
    """The robot's bodies in one PyBullet client: the base platform and the arm."""

    client: object
    base_id: int
    arm_id: int

    @classmethod
    def load(cls, client, visuals: bool = True) -> Robot:
        """The robot in `client`. `visuals=False` leaves out the arm's visual meshes
        (collision is the same; loading takes a sixth of the time): for a client that
        never draws."""
        shapes = [Box(half_extents=BASE_HALF_EXTENTS, pose=Pose(z=PLATFORM_HEIGHT / 2))]
        base_id = client.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=bullet.collision_shape(client, shapes),
            baseVisualShapeIndex=bullet.visual_shape(client, shapes),
        )
        client.changeVisualShape(base_id, -1, rgbaColor=(0.25, 0.25, 0.3, 1.0))
        flags = client.URDF_USE_SELF_COLLISION | client.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        if not visuals:
            flags |= client.URDF_IGNORE_VISUAL_SHAPES
        arm_id = client.loadURDF(str(model_path()), useFixedBase=True, flags=flags)
        robot = cls(client=client, base_id=base_id, arm_id=arm_id)
        for joint in FINGER_JOINTS:
            client.resetJointState(arm_id, joint, FINGER_OPEN)
        return robot

    @property
    def body_ids(self) -> tuple[int, int]:
        return (self.base_id, self.arm_id)

    def set_base(self, x: float, y: float, yaw: float) -> None:
        bullet.place(self.client, self.base_id, Pose(x=x, y=y, yaw=yaw))
        # The torso stands at the platform's centre; the arm faces forward.
        bullet.place(self.client, self.arm_id, Pose(x=x, y=y, yaw=yaw))

    def base(self) -> tuple[float, float, float]:
        pos, quat = self.client.getBasePositionAndOrientation(self.base_id)
        return (pos[0], pos[1], bullet.yaw_of(quat))

    def set_arm(self, q: tuple[float, ...] | list[float]) -> None:
        if len(q) != len(ARM_JOINTS):
            raise ValueError(f"arm configuration has {len(q)} values, expected {len(ARM_JOINTS)}")
        # One call for all joints: this is the motion planner's innermost step.
        self.client.resetJointStatesMultiDof(self.arm_id, ARM_JOINTS, [[v] for v in q])

    def arm(self) -> tuple[float, ...]:
        return tuple(self.client.getJointState(self.arm_id, j)[0] for j in ARM_JOINTS)


def base_footprint_radius() -> float:
    """Radius of a circle around the base centre that contains the platform."""
    return math.hypot(BASE_HALF_EXTENTS[0], BASE_HALF_EXTENTS[1])
