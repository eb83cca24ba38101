"""A reachability library: where the hand ends up, and pointing which way, for many arm
configurations; its nearest entries to a target seed inverse kinematics.

Damped-least-squares IK converges to whichever branch is closest to its seed, and a seed
far from the target (a nominal posture, a random draw) often lands on an elbow-up branch
that hits a fridge's frame, or on none at all near the torso's and wrist's limits. Seeds
taken from configurations whose hand already lies near the target pose converge in a few
iterations, on varied branches. The library is sampled once per machine (seeded, so every
process sees the same one) and cached as a .npy file beside the robot model.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from shared.world import bullet
from shared.world.robot import ARM_JOINTS, GRASP_LINK, Robot, model_path

SIZE = 50_000
SEED = 20261213
ORIENTATION_WEIGHT = 0.25  # metres per unit of approach-direction difference
IN_LINE_WEIGHT = 0.5  # per metre the elbow stands off the line behind the hand
ELBOW_LINK = 5  # panda_link4
CANDIDATES = 4  # nearest poses re-ranked by the elbow's line, per seed asked for


@functools.cache
def _library() -> np.ndarray:
    """Rows of (q[8], hand position[3], approach axis[3], elbow position[3]) in the base
    frame."""
    path = Path(f"{model_path().with_suffix('')}-reach-{SIZE}-{SEED}-v2.npy")
    if path.exists():
        return np.load(path)
    client = bullet.connect()
    try:
        robot = Robot.load(client, visuals=False)
        robot.set_base(0.0, 0.0, 0.0)
        info = [client.getJointInfo(robot.arm_id, j) for j in ARM_JOINTS]
        lower, upper = np.array([i[8] for i in info]), np.array([i[9] for i in info])
        qs = np.random.default_rng(SEED).uniform(lower, upper, size=(SIZE, len(ARM_JOINTS)))
        rows = np.empty((SIZE, len(ARM_JOINTS) + 9))
        for i, q in enumerate(qs):
            robot.set_arm(q)
            state = client.getLinkState(robot.arm_id, GRASP_LINK, computeForwardKinematics=True)
            axis = np.array(client.getMatrixFromQuaternion(state[5])).reshape(3, 3)[:, 2]
            elbow = client.getLinkState(robot.arm_id, ELBOW_LINK)[4]
            rows[i] = (*q, *state[4], *axis, *elbow)
    finally:
        client.disconnect()
    partial = path.with_suffix(".partial.npy")
    np.save(partial, rows)
    partial.replace(path)  # atomic: concurrent workers never read half a file
    return rows


@functools.cache
def _index():
    """A k-d tree over (hand position, weighted approach axis), for nearest-pose queries."""
    from scipy.spatial import cKDTree

    rows = _library()
    n = len(ARM_JOINTS)
    keys = np.hstack([rows[:, n : n + 3], ORIENTATION_WEIGHT * rows[:, n + 3 : n + 6]])
    return cKDTree(keys), rows


def nearest_seeds(
    base: tuple[float, float, float], position, approach, count: int
) -> list[tuple[float, ...]]:
    """Arm configurations whose hand is nearest the target (world frame) seen from `base`,
    preferring, among the nearest few, those whose elbow trails the hand along the approach
    (an arm reaching straight in, as into a fridge, rather than over or around it)."""
    x, y, yaw = base
    c, s = math.cos(-yaw), math.sin(-yaw)
    dx, dy = position[0] - x, position[1] - y
    local = np.array([c * dx - s * dy, s * dx + c * dy, position[2]])
    axis = np.array(
        [c * approach[0] - s * approach[1], s * approach[0] + c * approach[1], approach[2]]
    )
    tree, rows = _index()
    n = len(ARM_JOINTS)
    distance, found = tree.query(
        np.hstack([local, ORIENTATION_WEIGHT * axis]), k=CANDIDATES * count
    )
    to_elbow = rows[found, n + 6 : n + 9] - local
    behind = np.maximum(-to_elbow @ axis, 0.0)
    off_line = np.linalg.norm(to_elbow + behind[:, None] * axis, axis=1)
    ranked = found[np.argsort(distance + IN_LINE_WEIGHT * off_line)[:count]]
    return [tuple(float(v) for v in rows[i, :n]) for i in ranked]
