"""Replays of finished jobs' solutions, for GET /v1/jobs/{id}/replay.gif.

Drawn by the renderer service when the API has its URL (`renderer_url`: POST
/v1/replay, the token sent on), else in this process with the renderer's library (the
same code the service runs), so the dashboard shows replays with or without a renderer
running. Each GIF is kept in Redis under a hash of the solution and the drawing options
for as long as results are kept (`result_ttl`): a page polling a job draws it once, and
every API replica shares the copy.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

import httpx
from redis import Redis

from services.client import RendererClient, ServiceError
from services.planner.api.settings import Settings
from shared.schemas.solution import Solution

KEY = "pigi:replay:{}"
# Frame and size limits of a replay drawn for the API (the renderer service has its own,
# with the same defaults, and may refuse further).
MAX_FRAMES = 300
MAX_WIDTH, MAX_HEIGHT = 800, 600
DRAWING = "1"  # part of the cache key: raise it when the drawing changes


class ReplayRefused(ValueError):
    """The options cannot be drawn (a limit, an unknown camera): the line says which."""


class RendererUnavailable(RuntimeError):
    """The renderer service could not be reached, or failed."""


@dataclass(frozen=True)
class ReplayParams:
    fps: float = 10.0
    seconds: float = 10.0
    width: int | None = None
    height: int | None = None
    camera: str | None = None  # a camera of the problem set's preset, by name

    def check(self) -> None:
        frames = round(self.fps * self.seconds)
        if frames > MAX_FRAMES:
            raise ReplayRefused(
                f"frames (fps {self.fps:g} x seconds {self.seconds:g}) {frames} exceeds "
                f"the limit {MAX_FRAMES}"
            )
        for name, value, limit in (
            ("width", self.width, MAX_WIDTH),
            ("height", self.height, MAX_HEIGHT),
        ):
            if value is not None and value > limit:
                raise ReplayRefused(f"{name} {value} exceeds the limit {limit}")

    def body(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


def replay_key(solution: Solution, params: ReplayParams) -> str:
    text = json.dumps([DRAWING, params.body(), solution.model_dump(mode="json")], sort_keys=True)
    return KEY.format(hashlib.sha256(text.encode()).hexdigest())


class Replays:
    """`transport`: the renderer client's (tests hand in an httpx MockTransport)."""

    def __init__(
        self, connection: Redis, settings: Settings, transport: httpx.BaseTransport | None = None
    ) -> None:
        self.connection = connection
        self.settings = settings
        self.transport = transport

    def gif(self, solution: Solution, params: ReplayParams) -> tuple[bytes, bool]:
        """The replay's GIF, and whether it came from the cache. ReplayRefused,
        RendererUnavailable; RedisError from the cache."""
        params.check()
        key = replay_key(solution, params)
        cached = self.connection.get(key)
        if cached is not None:
            return cached, True
        gif = self._draw(solution, params)
        self.connection.set(key, gif, ex=self.settings.result_ttl)
        return gif, False

    def _draw(self, solution: Solution, params: ReplayParams) -> bytes:
        url = self.settings.renderer_url
        if url:
            body = {"solution": solution.model_dump(mode="json"), **params.body()}
            try:
                with RendererClient(
                    url,
                    self.settings.renderer_timeout,
                    transport=self.transport,
                    token=self.settings.token() or "",
                ) as client:
                    return client.replay(body)
            except ServiceError as err:
                if err.status_code == 422:
                    raise ReplayRefused(str(err)) from None
                raise RendererUnavailable(f"renderer at {url}: {err}") from None
        from services.renderer.replay import ReplayOptions, render_replay

        options = ReplayOptions(
            fps=params.fps,
            seconds=params.seconds,
            width=params.width,
            height=params.height,
            camera=params.camera,
        )
        try:
            return render_replay(solution, options).gif()
        except KeyError as err:
            raise ReplayRefused(f"camera: {err.args[0]}") from None
