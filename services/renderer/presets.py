"""Camera presets: named rules that place cameras for a scene, one registry for all.

A preset is a function of the scene (not of a built world) and of the regions a problem is
about, so the cameras, and hence the cache key, are known before anything is rendered.
`fridges` is the one camera of the Fridges problem sets (and of fridge-to-fridge-stapler);
`kitchens` is the paper's six or seven Kitchens views: a centre view, 4 along the row,
close-ups of the goal regions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from services.renderer.bounds import Ball, base_balls, link_balls, shape_balls
from services.renderer.camera import CameraSpec
from shared.domain.relations import locate
from shared.schemas import Box, Problem
from shared.schemas.scene import Category, Region, RegionKind, Scene

# A preset: the scene, and the regions it should look at closely (a problem's focus).
Preset = Callable[[Scene, Sequence[str]], list[CameraSpec]]

FRIDGES_FOV = 45.0
# 320x240, a quarter of 640x480's pixels and of its render time (TinyRenderer is
# raster-bound: 22 ms against 84 ms a frame here), rendered while K* runs beside it. The
# crops are 64 px whatever the view: doors and spaces span 30-70 px of it, tables 80-160,
# food 6-12 (upsampled, as at 640x480, where they span twice that). The shipped model's
# scores moved by 0.005 on average when its crops came from this size (docs/model.md).
FRIDGES_SIZE = (320, 240)
# Looking down on the scene from in front (-x), a little from the side, like a person
# standing behind the robot: table tops and open fridge interiors are both visible.
FRIDGES_DIRECTION = (1.0, 0.12, -0.55)
MARGIN = 1.06


def scene_balls(scene: Scene) -> list[Ball]:
    """Spheres that contain every body and link of the scene (the robot excluded); for a
    scene without bodies, one sphere about its bounds, so a camera still has something to
    frame."""
    balls: list[Ball] = []
    for body in scene.bodies:
        balls += base_balls(body)
        balls += [b for link in body.links for b in link_balls(body, link)]
    if not balls:
        lower, upper = np.asarray(scene.bounds.lower), np.asarray(scene.bounds.upper)
        centre = tuple(float(v) for v in (lower + upper) / 2)
        balls.append(Ball(centre, float(np.linalg.norm(upper - lower)) / 2))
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


def fridges(scene: Scene, focus: Sequence[str] = ()) -> list[CameraSpec]:
    """One camera that sees every planning object of a Fridges scene (`focus` unused)."""
    return [framing(scene_balls(scene), FRIDGES_DIRECTION, FRIDGES_FOV, FRIDGES_SIZE, "front")]


KITCHENS_FOV = 45.0
KITCHENS_SIZE = (640, 480)
# The centre view and the row views look at the row from in front (-x) and above; the
# close-ups of a basin or a pot look down into it, those of a cabinet or fridge into its
# front.
KITCHENS_DIRECTION = (1.0, 0.0, -0.45)
ROW_DIRECTION = (1.0, 0.0, -0.5)
LOOK_INTO_DIRECTION = (1.0, 0.0, -1.1)
LOOK_AT_FRONT_DIRECTION = (1.0, 0.0, -0.35)
ROW_CAMERAS = 4
MAX_CLOSE_UPS = 2


def kitchens(scene: Scene, focus: Sequence[str] = ()) -> list[CameraSpec]:
    """The paper's Kitchens views: one centre view of the whole scene, ROW_CAMERAS along
    the row (each framing its share of the scene along y) and close-ups of up to
    MAX_CLOSE_UPS regions: the `focus` regions (a problem's goal regions first, then where
    its goal items start), else the scene's basin and pot (else its first storage spaces)."""
    balls = scene_balls(scene)
    cameras = [framing(balls, KITCHENS_DIRECTION, KITCHENS_FOV, KITCHENS_SIZE, "centre")]
    ys = np.array([b.centre[1] for b in balls])
    edges = np.linspace(ys.min() - 1e-9, ys.max() + 1e-9, ROW_CAMERAS + 1)
    for i in range(ROW_CAMERAS):
        part = [b for b, y in zip(balls, ys, strict=True) if edges[i] <= y <= edges[i + 1]]
        cameras.append(
            framing(part or balls, ROW_DIRECTION, KITCHENS_FOV, KITCHENS_SIZE, f"row{i + 1}")
        )
    for region in close_up_regions(scene, focus):
        cameras.append(close_up(scene, region))
    return cameras


def close_up_regions(scene: Scene, focus: Sequence[str] = ()) -> list[Region]:
    """Up to MAX_CLOSE_UPS distinct regions to look at closely (see `kitchens`)."""
    names = [r.name for r in scene.regions]
    wanted = [n for n in focus if n in names]
    if not wanted:
        wanted = [
            r.name
            for r in scene.regions
            if r.kind == RegionKind.SPACE
            and scene.body(r.body).category in (Category.SINK, Category.POT)
        ]
    if not wanted:
        wanted = [r.name for r in scene.regions if r.kind == RegionKind.SPACE]
    return [scene.region(n) for n in dict.fromkeys(wanted)][:MAX_CLOSE_UPS]


def close_up(scene: Scene, region: Region) -> CameraSpec:
    """A camera framing one region: its box, and the body holding it (a basin or pot,
    looked into from above) or its doors as they stand (a cabinet or fridge)."""
    body = scene.body(region.body)
    frame = body.pose.compose(region.box_pose)
    balls = shape_balls(frame, Box(half_extents=tuple(max(h, 0.01) for h in region.half_extents)))
    if body.doors:
        balls += [b for door in body.doors for b in link_balls(body, door, samples=1)]
        direction = LOOK_AT_FRONT_DIRECTION
    else:
        balls += base_balls(body)
        direction = LOOK_INTO_DIRECTION
    return framing(balls, direction, KITCHENS_FOV, KITCHENS_SIZE, f"close-{region.name}")


def problem_focus(problem: Problem) -> list[str]:
    """The regions a problem is about: its goal regions, then where its goal items start."""
    goal_regions = [lit.args[1] for lit in problem.goal]
    starts = [locate(problem.scene, lit.args[0]) for lit in problem.goal]
    return list(dict.fromkeys([*goal_regions, *(r.name for r in starts if r is not None)]))


PRESETS: dict[str, Preset] = {"fridges": fridges, "kitchens": kitchens}
PROBLEM_SET_PRESETS: dict[str, str] = {
    "table-to-fridge": "fridges",
    "fridge-to-fridge": "fridges",
    "fridge-to-fridge-stapler": "fridges",
    "counter-to-storage": "kitchens",
    "counter-to-pot": "kitchens",
    "pot-to-storage": "kitchens",
    "counter-to-sink": "kitchens",
    "sink-to-storage": "kitchens",
}


def cameras_for(preset: str, scene: Scene, focus: Sequence[str] = ()) -> list[CameraSpec]:
    """The cameras of a named preset for `scene`, close-ups (where the preset has them) on
    the `focus` regions (KeyError naming the known presets)."""
    if preset not in PRESETS:
        raise KeyError(f"unknown camera preset {preset!r}; known: {sorted(PRESETS)}")
    return PRESETS[preset](scene, focus)


def preset_for_problem_set(problem_set: str) -> str:
    return PROBLEM_SET_PRESETS.get(problem_set, "fridges")
