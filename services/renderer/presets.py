"""Camera presets: named rules that place cameras for a scene, one registry for all.

A preset is a function of the scene (not of a built world), so the cameras, and hence the
cache key, are known before anything is rendered. `fridges` is the one camera used for
the Fridges problem sets; `kitchens` (4 cameras in a row plus close-ups of up to two
storage spaces) is defined for the later Kitchens problem set and is not used yet.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from services.renderer.bounds import Ball, base_balls, link_balls
from services.renderer.camera import CameraSpec
from shared.schemas.scene import RegionKind, Scene

Preset = Callable[[Scene], list[CameraSpec]]

FRIDGES_FOV = 45.0
FRIDGES_SIZE = (640, 480)
# Looking down on the scene from in front (-x), a little from the side, like a person
# standing behind the robot: table tops and open fridge interiors are both visible.
FRIDGES_DIRECTION = (1.0, 0.12, -0.55)
MARGIN = 1.06


def scene_balls(scene: Scene) -> list[Ball]:
    """Spheres that contain every body and link of the scene (the robot excluded)."""
    balls: list[Ball] = []
    for body in scene.bodies:
        balls += base_balls(body)
        balls += [b for link in body.links for b in link_balls(body, link)]
    return balls


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def framing(
    balls: list[Ball],
    direction,
    fov: float,
    size: tuple[int, int],
    name: str = "camera",
    up=(0.0, 0.0, 1.0),
) -> CameraSpec:
    """The camera looking along `direction` at the balls' centre, just far enough away that
    every ball fits in the image (a conservative test: ball radius added on both axes)."""
    centres = np.array([b.centre for b in balls])
    radii = np.array([b.radius for b in balls])
    lo, hi = (centres - radii[:, None]).min(0), (centres + radii[:, None]).max(0)
    target = (lo + hi) / 2
    forward = _unit(direction)
    right = _unit(np.cross(forward, up))
    upward = np.cross(right, forward)
    width, height = size
    tan_v = math.tan(math.radians(fov) / 2)
    tan_h = tan_v * width / height
    offsets = centres - target
    along = offsets @ forward
    need_h = (np.abs(offsets @ right) + radii) / tan_h - along
    need_v = (np.abs(offsets @ upward) + radii) / tan_v - along
    distance = float(max(need_h.max(), need_v.max(), 0.5)) * MARGIN
    position = target - forward * distance
    reach = float((np.linalg.norm(offsets, axis=1) + radii).max())
    return CameraSpec(
        name=name,
        position=tuple(round(float(v), 6) for v in position),
        target=tuple(round(float(v), 6) for v in target),
        up=up,
        fov=fov,
        width=width,
        height=height,
        near=round(max(0.05, distance - reach - 0.1), 6),
        far=round(distance + reach + 0.5, 6),
    )


def fridges(scene: Scene) -> list[CameraSpec]:
    """One camera that sees every planning object of a Fridges scene."""
    return [framing(scene_balls(scene), FRIDGES_DIRECTION, FRIDGES_FOV, FRIDGES_SIZE, "front")]


def kitchens(scene: Scene) -> list[CameraSpec]:
    """For the later Kitchens set: 4 cameras in a row along y, each framing its quarter of
    the scene, and close-ups of up to two storage spaces. Not used by the Fridges sets."""
    balls = scene_balls(scene)
    ys = np.array([b.centre[1] for b in balls])
    edges = np.linspace(ys.min() - 1e-9, ys.max() + 1e-9, 5)
    cameras = []
    for i in range(4):
        part = [b for b, y in zip(balls, ys, strict=True) if edges[i] <= y <= edges[i + 1]]
        cameras.append(
            framing(part or balls, FRIDGES_DIRECTION, FRIDGES_FOV, FRIDGES_SIZE, f"row{i + 1}")
        )
    spaces = [r for r in scene.regions if r.kind == RegionKind.SPACE][:2]
    for region in spaces:
        body = scene.body(region.body)
        near = base_balls(body) + [b for ln in body.links for b in link_balls(body, ln)]
        cameras.append(
            framing(near, (1.0, 0.0, -0.3), FRIDGES_FOV, FRIDGES_SIZE, f"close-{region.name}")
        )
    return cameras


PRESETS: dict[str, Preset] = {"fridges": fridges, "kitchens": kitchens}
PROBLEM_SET_PRESETS: dict[str, str] = {
    "table-to-fridge": "fridges",
    "fridge-to-fridge": "fridges",
    "kitchens": "kitchens",
}


def cameras_for(preset: str, scene: Scene) -> list[CameraSpec]:
    """The cameras of a named preset for `scene` (KeyError naming the known presets)."""
    if preset not in PRESETS:
        raise KeyError(f"unknown camera preset {preset!r}; known: {sorted(PRESETS)}")
    return PRESETS[preset](scene)


def preset_for_problem_set(problem_set: str) -> str:
    return PROBLEM_SET_PRESETS.get(problem_set, "fridges")
