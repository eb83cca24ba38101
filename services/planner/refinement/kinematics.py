"""Inverse kinematics of the Panda on its base, checked by forward kinematics.

PyBullet's damped-least-squares IK is seeded from the current joint state, so we restart
it from seeds (the reachability library's nearest configurations, nominal postures, random
draws from the caller's generator) and accept an answer only when forward kinematics puts
the grasp frame within tolerance of the target.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from services.planner.refinement.reach_library import nearest_seeds
from shared.world import World
from shared.world.robot import ARM_JOINTS, GRASP_LINK  # grasp target: z out of the hand

POSITION_TOLERANCE = 0.005
ANGLE_TOLERANCE = 0.05
# A round of IK that ends farther than this from the target has stalled (at joint limits
# or a singularity), and further rounds from there were never seen to converge: of 789
# seeds that converged in a later round, none ended its first round beyond 0.19 m, while
# 38% of the seeds that never converged did. Such a seed is given up.
STALL_DISTANCE = 0.2
ROUNDS = 3  # IK rounds per seed, each from the previous round's answer
# Arm postures (reaching forward low, level and high, torso mid-way) that IK converges
# well from, tried after the reachability library's seeds.
NOMINAL_SEEDS = (
    (0.35, 0.0, 0.4, 0.0, -2.0, 0.0, 2.4, 0.785),
    (0.35, 0.0, 0.2, 0.0, -1.6, 0.0, 1.8, 0.785),
    (0.35, 0.0, -0.3, 0.0, -1.8, 0.0, 1.5, 0.785),
)
LIBRARY_SEEDS = 12  # seeds from the reachability library, nearest the target first
Quat = tuple[float, float, float, float]
Vec = tuple[float, float, float]


def joint_limits(world: World) -> tuple[np.ndarray, np.ndarray]:
    info = [world.client.getJointInfo(world.robot.arm_id, j) for j in ARM_JOINTS]
    return np.array([i[8] for i in info]), np.array([i[9] for i in info])


def grasp_frame(world: World) -> tuple[Vec, Quat]:
    state = world.client.getLinkState(world.robot.arm_id, GRASP_LINK, computeForwardKinematics=True)
    return state[4], state[5]


def quat_angle(a: Quat, b: Quat) -> float:
    dot = abs(sum(x * y for x, y in zip(a, b, strict=True)))
    return 2 * math.acos(min(1.0, dot))


class ArmIK:
    def __init__(self, world: World, rng: np.random.Generator, restarts: int = 2) -> None:
        self.world = world
        self.rng = rng
        self.restarts = restarts
        self.lower, self.upper = joint_limits(world)
        self.calls = 0
        self.successes = 0

    def solve(
        self,
        position: Vec,
        orientation: Quat,
        seed: tuple[float, ...] | None = None,
        restart: bool = True,
    ):
        """Joint angles placing the grasp frame at the target, or None. Leaves the arm there.

        With `restart=False` only `seed` is tried: for continuing a path smoothly."""
        return next(self.solutions(position, orientation, seed, restart), None)

    def solutions(
        self,
        position: Vec,
        orientation: Quat,
        seed: tuple[float, ...] | None = None,
        restart: bool = True,
    ) -> Iterator[tuple[float, ...]]:
        """IK solutions from successive seeds (the given one, nominal postures, random
        draws): a redundant arm reaches one target many ways (elbow up, out to a side), and
        the caller takes the first that its collision checks accept. Leaves the arm at the
        latest one."""
        self.calls += 1
        seeds = [seed] if seed is not None else []
        if restart or seed is None:
            axis = np.array(self.world.client.getMatrixFromQuaternion(orientation)).reshape(3, 3)
            base = self.world.robot.base()
            seeds += nearest_seeds(base, position, axis[:, 2], LIBRARY_SEEDS)
            seeds += NOMINAL_SEEDS
            seeds += [tuple(self.rng.uniform(self.lower, self.upper)) for _ in range(self.restarts)]
        for start in seeds:
            q = self._converge(position, orientation, start)
            if q is not None:
                self.successes += 1
                yield q

    def _converge(self, position: Vec, orientation: Quat, start) -> tuple[float, ...] | None:
        robot = self.world.robot
        c = self.world.client
        robot.set_arm(start)
        for _ in range(ROUNDS):
            q = c.calculateInverseKinematics(
                robot.arm_id,
                GRASP_LINK,
                position,
                orientation,
                lowerLimits=list(self.lower),
                upperLimits=list(self.upper),
                jointRanges=list(self.upper - self.lower),
                restPoses=list(start),
                maxNumIterations=100,
                residualThreshold=1e-4,
            )[: len(ARM_JOINTS)]
            q = tuple(float(v) for v in np.clip(q, self.lower, self.upper))
            robot.set_arm(q)
            reached, quat = grasp_frame(self.world)
            error = math.dist(reached, position)
            if error < POSITION_TOLERANCE and quat_angle(quat, orientation) < ANGLE_TOLERANCE:
                return q
            if error > STALL_DISTANCE:
                return None
        return None
