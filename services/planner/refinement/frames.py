"""Rigid transforms for grasps: building gripper orientations from axes."""

from __future__ import annotations

import math

import numpy as np

Quat = tuple[float, float, float, float]
Vec = tuple[float, float, float]
Transform = tuple[Vec, Quat]


def quat_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> Quat:
    """Quaternion (x, y, z, w) of the rotation whose columns are the given unit axes."""
    m = np.column_stack([x, y, z])
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, qx = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        qy, qz = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, qx = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        qy, qz = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, qx = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        qy, qz = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, qx = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        qy, qz = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    return (float(qx), float(qy), float(qz), float(w))


def gripper_orientation(approach: np.ndarray, opening: np.ndarray) -> Quat:
    """Hand orientation whose z points along `approach` and whose fingers open along `opening`."""
    z = approach / np.linalg.norm(approach)
    y = opening - np.dot(opening, z) * z
    y /= np.linalg.norm(y)
    return quat_from_axes(np.cross(y, z), y, z)


def offset(position: Vec, direction: np.ndarray, distance: float) -> Vec:
    return tuple(float(v) for v in np.asarray(position) + distance * np.asarray(direction))
