"""The Renderer: scene + cameras in, per-object segmented images and crops out.

Raw views (RGB + mask per camera) are cached; crops are cheap and recomputed from them, so
changing the crop size or padding never needs a re-render. Body ids are those a fresh
client assigns (scene order from 0), which lets a fully cached request skip building the
world; the render world checks that its ids agree.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from services.renderer.cache import ViewCache, scene_hash, view_key
from services.renderer.camera import CameraSpec
from services.renderer.crops import DEFAULT_CROP, DEFAULT_PADDING, ObjectView, object_view
from services.renderer.engine import RawView, RendererChoice, RenderWorld
from services.renderer.presets import cameras_for, preset_for_problem_set, problem_focus
from services.renderer.segments import Segment, plan_segments
from shared.schemas.scene import Scene


def expected_ids(scene: Scene) -> tuple[dict[str, int], dict[tuple[str, str], int]]:
    """The body ids and link indices a fresh render world gives the scene."""
    body_ids = {body.name: i for i, body in enumerate(scene.bodies)}
    links = {(b.name, ln.name): i for b in scene.bodies for i, ln in enumerate(b.links)}
    return body_ids, links


@dataclass(frozen=True)
class CameraView:
    """One camera's render and every planning object as seen from it."""

    camera: CameraSpec
    rgb: np.ndarray
    mask: np.ndarray
    objects: dict[str, ObjectView]
    cached: bool


@dataclass(frozen=True)
class RenderResult:
    renderer: str
    scene_hash: str
    segments: list[Segment]
    views: list[CameraView]

    @property
    def object_names(self) -> list[str]:
        return [s.name for s in self.segments]

    def crops(self, name: str) -> list[np.ndarray]:
        """The object's crop from each camera, in camera order."""
        return [view.objects[name].crop for view in self.views]

    def segment(self, name: str) -> Segment:
        return next(s for s in self.segments if s.name == name)


@dataclass
class Renderer:
    """Renders scenes into per-object crops, with a view cache (see `cache.py`)."""

    renderer: RendererChoice = "tiny"
    crop_size: int = DEFAULT_CROP
    padding: float = DEFAULT_PADDING
    cache_entries: int = 128
    cache_dir: str | Path | None = None
    cache: ViewCache = field(init=False)

    def __post_init__(self) -> None:
        self.cache = ViewCache(self.cache_entries, self.cache_dir)

    def cameras(
        self, scene: Scene, preset: str = "fridges", focus: Sequence[str] = ()
    ) -> list[CameraSpec]:
        return cameras_for(preset, scene, focus)

    def render(
        self,
        scene: Scene,
        cameras: list[CameraSpec] | str = "fridges",
        crop_size: int | None = None,
        focus: Sequence[str] = (),
    ) -> RenderResult:
        """Render `scene` from `cameras` (specs, or a preset name with the regions its
        close-ups look at) and cut out every object."""
        if isinstance(cameras, str):
            cameras = cameras_for(cameras, scene, focus)
        digest = scene_hash(scene)
        keys = [view_key(digest, cam, self.renderer) for cam in cameras]
        raws: list[RawView | None] = [
            self.cache.get(k, c) for k, c in zip(keys, cameras, strict=True)
        ]
        cached = [raw is not None for raw in raws]
        missing = [i for i, raw in enumerate(raws) if raw is None]
        if missing:
            with RenderWorld(scene, self.renderer) as world:
                if (world.world.body_ids, world.world.link_indices) != expected_ids(scene):
                    raise RuntimeError("render world body ids differ from a fresh client's")
                for i in missing:
                    raws[i] = world.render(cameras[i])
                    self.cache.put(keys[i], raws[i])
        segments = plan_segments(scene, *expected_ids(scene))
        size = crop_size or self.crop_size
        views = [
            CameraView(
                camera=raw.camera,
                rgb=raw.rgb,
                mask=raw.mask,
                objects={
                    s.name: object_view(s.name, raw.rgb, s.pixels(raw.mask), size, self.padding)
                    for s in segments
                },
                cached=hit,
            )
            for raw, hit in zip(raws, cached, strict=True)
        ]
        used = sorted({raw.renderer for raw in raws}) if raws else [self.renderer]
        return RenderResult("+".join(used), digest, segments, views)

    def problem_cameras(self, problem) -> list[CameraSpec]:
        """A problem's cameras: its problem set's preset, close-ups on its goal."""
        preset = preset_for_problem_set(problem.problem_set)
        return cameras_for(preset, problem.scene, problem_focus(problem))

    def render_problem(self, problem) -> RenderResult:
        """A problem's scene from its problem set's preset cameras, close-ups on its goal."""
        return self.render(problem.scene, self.problem_cameras(problem))
