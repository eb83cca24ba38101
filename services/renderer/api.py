"""The renderer as an HTTP service: `create_app(settings)` builds it, `serve` runs it.

POST /v1/render takes a scene (or a problem) and a camera preset or explicit cameras and
returns each planning object's crops (PNG base64, or one base64 npz), the object-to-segment
map and which renderer ran. POST /v1/replay takes a Solution and answers an animated GIF
of the robot carrying it out (services/renderer/replay.py). Limits from Settings are
checked before rendering and refused with a 422 that names the limit (`max_objects` and
`max_shapes` are the scorer's too).
services.api_guard adds the optional bearer token, the body limit and JSON error bodies.
Metrics go to a registry of the app's own.
"""

from __future__ import annotations

import time
from typing import Annotated, Literal

import numpy as np
import uvicorn
from fastapi import FastAPI, HTTPException, Response
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Histogram,
    generate_latest,
)
from pydantic import BaseModel, ConfigDict, Field, model_validator

from services.api_guard import guard
from services.renderer.camera import CameraSpec
from services.renderer.encode import b64, npz_bytes, png_bytes
from services.renderer.pipeline import Renderer, RenderResult
from services.renderer.presets import (
    PRESETS,
    cameras_for,
    preset_for_problem_set,
    problem_focus,
)
from services.renderer.replay import DEFAULT_FPS, DEFAULT_SECONDS, ReplayOptions, render_replay
from services.renderer.settings import Settings
from shared.schemas.limits import MAX_NAME, scene_over_limit
from shared.schemas.problem import Problem
from shared.schemas.scene import Scene
from shared.schemas.solution import Solution


class RenderRequest(BaseModel):
    """A scene or a problem (exactly one), and a preset or explicit cameras (at most one)."""

    scene: Scene | None = None
    problem: Problem | None = None
    preset: str | None = Field(None, max_length=MAX_NAME)
    cameras: list[CameraSpec] | None = Field(None, min_length=1, max_length=64)
    crop_size: int | None = Field(None, ge=8, le=4096)
    format: Literal["png", "npz"] = "png"
    include_views: bool = False

    @model_validator(mode="after")
    def _check(self) -> RenderRequest:
        if (self.scene is None) == (self.problem is None):
            raise ValueError("give exactly one of `scene` and `problem`")
        if self.preset is not None and self.cameras is not None:
            raise ValueError("give at most one of `preset` and `cameras`")
        return self

    def the_scene(self) -> Scene:
        return self.scene if self.scene is not None else self.problem.scene

    def the_preset(self) -> str:
        if self.preset is not None:
            return self.preset
        return preset_for_problem_set(self.problem.problem_set) if self.problem else "fridges"

    def the_focus(self) -> list[str]:
        """The regions a preset's close-ups look at: a problem's goal, else none."""
        return problem_focus(self.problem) if self.problem else []


class ReplayRequest(BaseModel):
    """A Solution and how to draw it: `camera` names one of the preset's cameras (default
    its first) or is a camera spec; `width` and `height` default to that spec's size, else
    320x240; `fps` x `seconds` frames."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    solution: Solution
    preset: str | None = Field(None, max_length=MAX_NAME)
    camera: CameraSpec | Annotated[str, Field(max_length=MAX_NAME)] | None = None
    width: int | None = Field(None, ge=8, le=4096)
    height: int | None = Field(None, ge=8, le=4096)
    fps: float = Field(DEFAULT_FPS, gt=0, le=50)
    seconds: float = Field(DEFAULT_SECONDS, gt=0, le=600)

    def options(self) -> ReplayOptions:
        return ReplayOptions(
            fps=self.fps,
            seconds=self.seconds,
            width=self.width,
            height=self.height,
            preset=self.preset,
            camera=self.camera,
        )


class ObjectCrops(BaseModel):
    kind: str
    segment: list[dict]
    visible: list[bool]
    bbox: list[list[int] | None]
    crops: list[str] | None = None  # base64 PNG per camera (format "png")


class RenderResponse(BaseModel):
    renderer: str
    scene_hash: str
    format: Literal["png", "npz"]
    crop_size: int
    cameras: list[CameraSpec]
    cached: list[bool]
    objects: dict[str, ObjectCrops]
    npz: str | None = None  # base64 npz: one (cameras, S, S, 3) array per object name
    views: list[str] | None = None  # base64 PNG of each camera's full RGB view


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "pigi_renderer_requests", "Render requests", ["outcome"], registry=self.registry
        )
        self.views = Counter(
            "pigi_renderer_views", "Camera views served", ["cached"], registry=self.registry
        )
        self.seconds = Histogram(
            "pigi_renderer_render_seconds", "Time to render a request", registry=self.registry
        )
        self.replays = Counter(
            "pigi_renderer_replays", "Replay requests", ["outcome"], registry=self.registry
        )
        self.replay_seconds = Histogram(
            "pigi_renderer_replay_seconds",
            "Time to replay and draw a solution",
            buckets=(0.5, 1, 2, 5, 10, 20, 60, float("inf")),
            registry=self.registry,
        )


def _limit(name: str, value: int, limit: int, what: str) -> None:
    if value > limit:
        raise HTTPException(422, f"{what} {value} exceeds the limit {name}={limit}")


def _check_scene(settings: Settings, scene: Scene) -> None:
    over = scene_over_limit(scene, settings.max_objects, settings.max_shapes)
    if over is not None:
        raise HTTPException(422, f"scene: {over}")


def _check_limits(settings: Settings, cameras: list[CameraSpec], crop: int) -> None:
    _limit("max_cameras", len(cameras), settings.max_cameras, "number of cameras")
    _limit("max_crop_size", crop, settings.max_crop_size, "crop size")
    for cam in cameras:
        _limit("max_width", cam.width, settings.max_width, f"camera {cam.name!r} width")
        _limit("max_height", cam.height, settings.max_height, f"camera {cam.name!r} height")


def _check_replay(settings: Settings, request: ReplayRequest) -> ReplayOptions:
    """The request's options, or a 422 naming the field or the limit it is over."""
    solution = request.solution
    _check_scene(settings, solution.problem.scene)
    options = request.options()
    _limit(
        "max_replay_frames",
        options.frames,
        settings.max_replay_frames,
        f"frames (fps {options.fps:g} x seconds {options.seconds:g})",
    )
    waypoints = sum(len(s) for s in solution.segments)
    _limit("max_replay_waypoints", waypoints, settings.max_replay_waypoints, "solution waypoints")
    if request.preset is not None and request.preset not in PRESETS:
        raise HTTPException(
            422, f"preset: unknown camera preset {request.preset!r}; known: {sorted(PRESETS)}"
        )
    width, height = options.size
    _limit("max_replay_width", width, settings.max_replay_width, "width")
    _limit("max_replay_height", height, settings.max_replay_height, "height")
    return options


def _response(result: RenderResult, request: RenderRequest, crop: int) -> RenderResponse:
    objects = {}
    for seg in result.segments:
        seen = [view.objects[seg.name] for view in result.views]
        objects[seg.name] = ObjectCrops(
            kind=seg.kind.value,
            segment=seg.as_dict()["parts"],
            visible=[o.visible for o in seen],
            bbox=[list(o.bbox) if o.bbox else None for o in seen],
            crops=[b64(png_bytes(o.crop)) for o in seen] if request.format == "png" else None,
        )
    npz = None
    if request.format == "npz":
        npz = b64(npz_bytes({name: np.stack(result.crops(name)) for name in objects}))
    return RenderResponse(
        renderer=result.renderer,
        scene_hash=result.scene_hash,
        format=request.format,
        crop_size=crop,
        cameras=[v.camera for v in result.views],
        cached=[v.cached for v in result.views],
        objects=objects,
        npz=npz,
        views=[b64(png_bytes(v.rgb)) for v in result.views] if request.include_views else None,
    )


def create_app(settings: Settings | None = None) -> FastAPI:
    """A renderer app with its own Renderer (and cache) and its own metrics registry."""
    settings = settings or Settings()
    renderer = Renderer(
        renderer=settings.renderer,
        crop_size=settings.crop_size,
        padding=settings.padding,
        cache_entries=settings.cache_entries,
        cache_dir=settings.cache_dir,
    )
    metrics = Metrics()
    app = FastAPI(title="pigi renderer", version="1", description=__doc__)
    app.state.settings, app.state.renderer, app.state.metrics = settings, renderer, metrics
    guard(app, settings)

    @app.get("/healthz")
    def healthz() -> dict:
        return {"status": "ok"}

    @app.get("/readyz")
    def readyz() -> dict:
        return {"status": "ready", "renderer": settings.renderer, "presets": sorted(PRESETS)}

    @app.get("/metrics")
    def metrics_endpoint() -> Response:
        return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)

    @app.post("/v1/render", response_model=RenderResponse, response_model_exclude_none=True)
    def render(request: RenderRequest) -> RenderResponse:
        scene = request.the_scene()
        crop = request.crop_size or settings.crop_size
        try:
            _check_scene(settings, scene)  # first: placing cameras walks every shape
            cameras = request.cameras or cameras_for(
                request.the_preset(), scene, request.the_focus()
            )
            _check_limits(settings, cameras, crop)
        except KeyError as err:
            metrics.requests.labels("refused").inc()
            raise HTTPException(422, f"preset: {err.args[0]}") from None
        except HTTPException:
            metrics.requests.labels("refused").inc()
            raise
        start = time.perf_counter()
        result = renderer.render(scene, cameras, crop_size=crop)
        metrics.seconds.observe(time.perf_counter() - start)
        for view in result.views:
            metrics.views.labels(str(view.cached).lower()).inc()
        metrics.requests.labels("ok").inc()
        return _response(result, request, crop)

    @app.post(
        "/v1/replay",
        response_class=Response,
        responses={200: {"content": {"image/gif": {}}, "description": "an animated GIF"}},
    )
    def replay(request: ReplayRequest) -> Response:
        try:
            options = _check_replay(settings, request)
        except HTTPException:
            metrics.replays.labels("refused").inc()
            raise
        start = time.perf_counter()
        try:
            result = render_replay(request.solution, options)
        except KeyError as err:  # a camera name the preset does not have
            metrics.replays.labels("refused").inc()
            raise HTTPException(422, f"camera: {err.args[0]}") from None
        gif = result.gif()
        metrics.replay_seconds.observe(time.perf_counter() - start)
        metrics.replays.labels("ok").inc()
        headers = {
            "x-replay-frames": str(len(result.frames)),
            "x-replay-valid": "false" if result.violation else "true",
        }
        return Response(gif, media_type="image/gif", headers=headers)

    return app


def serve(settings: Settings | None = None, host: str = "127.0.0.1", port: int = 8003) -> None:
    """Run the renderer service with uvicorn until interrupted."""
    uvicorn.run(create_app(settings), host=host, port=port, log_level="warning")
