"""Animated replay of a Solution: the robot carrying out the plan, seen from a camera.

The replay is the validator's (`services.planner.validator.Replay`): a fresh World with
the robot, posed waypoint by waypoint and checked at each one, so the held item moves
with the hand and doors swing exactly as the validator saw them. Frames are the
waypoints spread evenly over `seconds` at `fps` (a short solution repeats waypoints, so
the duration is always the one asked for); each is captioned with the action being
carried out. Where the validator finds a violation, that frame is drawn with a red border
and the violation named, and held to the end: nothing after it was checked.

The camera is one of the renderer's preset cameras (default: the problem set's preset,
its first camera), reframed along its own direction so that the robot's whole path is in
view too, or a CameraSpec used as given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.planner.validator import Replay, Step, Violation
from services.renderer.animation import caption, gif_bytes, mp4_bytes
from services.renderer.bounds import Ball
from services.renderer.camera import CameraSpec
from services.renderer.engine import capture
from services.renderer.presets import (
    cameras_for,
    framing,
    preset_for_problem_set,
    problem_focus,
    scene_balls,
)
from shared.schemas.solution import Solution
from shared.world.bullet import pb

DEFAULT_FPS = 10
DEFAULT_SECONDS = 10.0
DEFAULT_SIZE = (320, 240)
# A ball round the robot at each base pose it takes: platform, raised torso and arm.
ROBOT_BALL_HEIGHT = 0.6
ROBOT_BALL_RADIUS = 0.4


@dataclass(frozen=True)
class ReplayOptions:
    """What to draw: `camera` names one of the preset's cameras or is a CameraSpec (None:
    the preset's first); `width` and `height` default to the CameraSpec's own size, else
    320x240."""

    fps: float = DEFAULT_FPS
    seconds: float = DEFAULT_SECONDS
    width: int | None = None
    height: int | None = None
    preset: str | None = None  # None: the problem set's preset
    camera: str | CameraSpec | None = None

    @property
    def frames(self) -> int:
        return max(1, round(self.fps * self.seconds))

    @property
    def size(self) -> tuple[int, int]:
        """The frames' (width, height)."""
        spec = self.camera if isinstance(self.camera, CameraSpec) else None
        default = (spec.width, spec.height) if spec is not None else DEFAULT_SIZE
        return self.width or default[0], self.height or default[1]


@dataclass(frozen=True)
class Frame:
    image: np.ndarray  # HxWx3 uint8, captioned
    caption: str
    step: Step | None  # None: the scene before any waypoint
    violation: str | None = None


@dataclass(frozen=True)
class ReplayResult:
    frames: list[Frame]
    fps: float
    camera: CameraSpec
    waypoints: int  # in the whole solution
    rendered: int  # distinct images drawn
    violation: str | None = None  # the validator's, if it refused the solution

    @property
    def images(self) -> list[np.ndarray]:
        return [f.image for f in self.frames]

    @property
    def seconds(self) -> float:
        return len(self.frames) / self.fps

    def gif(self) -> bytes:
        return gif_bytes(self.images, self.fps)

    def mp4(self) -> bytes:
        return mp4_bytes(self.images, self.fps)


def robot_balls(solution: Solution) -> list[Ball]:
    """Balls round the robot at every base pose of the solution (and where it starts)."""
    bases = {tuple(round(v, 2) for v in solution.problem.scene.robot.base[:2])}
    for segment in solution.segments:
        bases |= {(round(b[0], 2), round(b[1], 2)) for b in segment.base}
    return [Ball((x, y, ROBOT_BALL_HEIGHT), ROBOT_BALL_RADIUS) for x, y in sorted(bases)]


def replay_camera(solution: Solution, options: ReplayOptions) -> CameraSpec:
    """The camera the replay is drawn from (KeyError naming the choices for an unknown
    preset or camera name)."""
    if isinstance(options.camera, CameraSpec):
        return options.camera.resized(*options.size)
    scene = solution.problem.scene
    preset = options.preset or preset_for_problem_set(solution.problem.problem_set)
    cameras = cameras_for(preset, scene, problem_focus(solution.problem))
    if options.camera is None:
        chosen = cameras[0]
    else:
        named = {c.name: c for c in cameras}
        if options.camera not in named:
            raise KeyError(
                f"preset {preset!r} has no camera {options.camera!r}; it has {sorted(named)}"
            )
        chosen = named[options.camera]
    direction = np.subtract(chosen.target, chosen.position)
    balls = scene_balls(scene) + robot_balls(solution)
    return framing(balls, direction, chosen.fov, options.size, chosen.name, chosen.up)


def frame_steps(waypoints: int, frames: int) -> list[int]:
    """Which waypoint each frame shows: `frames` indices spread evenly from the first
    waypoint to the last (repeating waypoints when there are fewer)."""
    if waypoints <= 0:
        return [0] * frames
    if frames == 1:
        return [waypoints - 1]
    return [round(j * (waypoints - 1) / (frames - 1)) for j in range(frames)]


def _caption(solution: Solution, step: Step | None) -> str:
    plan = solution.plan
    if plan is None or step is None or not 0 <= step.action < len(plan):
        return "start"
    return f"{step.action + 1}/{len(plan)} {plan.actions[step.action]}"


def render_replay(solution: Solution, options: ReplayOptions | None = None) -> ReplayResult:
    """Replay the solution in the validator and draw it (see the module's docstring)."""
    options = options or ReplayOptions()
    camera = replay_camera(solution, options)
    waypoints = sum(len(s) for s in solution.segments)
    wanted = frame_steps(waypoints, options.frames)
    shown: dict[int, list[int]] = {}
    for j, index in enumerate(wanted):
        shown.setdefault(index, []).append(j)
    frames: list[Frame | None] = [None] * len(wanted)
    rendered = 0
    violation = None

    def draw(replay: Replay, step: Step | None, refused: str | None = None) -> Frame:
        nonlocal rendered
        rendered += 1
        rgb, _ = capture(
            replay.world.client, camera, pb.ER_TINY_RENDERER, pb.ER_NO_SEGMENTATION_MASK
        )
        text = _caption(solution, step)
        return Frame(caption(rgb, text, refused), text, step, refused)

    with Replay(solution, visuals=True) as replay:
        try:
            for step in replay.steps():
                if step.index in shown:
                    frame = draw(replay, step)
                    for j in shown[step.index]:
                        frames[j] = frame
        except Violation as err:
            violation = str(err)
            marked = draw(replay, replay.at, violation)
            undrawn = [j for j, f in enumerate(frames) if f is None]
            first = undrawn[0] if undrawn else len(frames) - 1  # refused at the end
            frames[first:] = [marked] * (len(frames) - first)
        if waypoints == 0 and violation is None:
            frames = [draw(replay, None)] * len(wanted)
    return ReplayResult(
        frames=frames,
        fps=options.fps,
        camera=camera,
        waypoints=waypoints,
        rendered=rendered,
        violation=violation,
    )
