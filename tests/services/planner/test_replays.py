"""Replays for the planner API (services/planner/api/replays.py): drawn by the renderer
service when the API has its URL (the token sent on), in-process otherwise, kept in
Redis by solution and options; the renderer's refusals and absence said as such."""

from __future__ import annotations

import httpx
import pytest
from fastapi.testclient import TestClient
from redis import Redis

from services.planner.api.replays import (
    RendererUnavailable,
    ReplayParams,
    ReplayRefused,
    Replays,
    replay_key,
)
from services.planner.api.settings import Settings
from services.renderer.api import create_app as renderer_app
from services.renderer.settings import Settings as RendererSettings
from services.stack.stack import free_port
from tests.builders import one_fridge_solution

TINY = ReplayParams(fps=2, seconds=1, width=48, height=36)


@pytest.fixture(scope="module")
def solution():
    return one_fridge_solution()


@pytest.fixture
def connection(redis_url):
    connection = Redis.from_url(redis_url)
    yield connection
    for key in connection.scan_iter("pigi:replay:*"):
        connection.delete(key)


def forward_to(app) -> tuple[httpx.MockTransport, list[httpx.Request]]:
    """A transport handing each request to `app` in-process, and the requests it saw."""
    client, seen = TestClient(app), []

    def handle(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        reply = client.post(request.url.path, content=request.content, headers=request.headers)
        return httpx.Response(
            reply.status_code,
            headers={"content-type": reply.headers["content-type"]},
            content=reply.content,
        )

    return httpx.MockTransport(handle), seen


def test_drawn_by_the_renderer_service_with_the_token_then_cached(redis_url, connection, solution):
    transport, seen = forward_to(renderer_app(RendererSettings(api_token="t0ken")))
    settings = Settings(redis_url=redis_url, renderer_url="http://renderer:8003", api_token="t0ken")
    replays = Replays(connection, settings, transport)
    gif, cached = replays.gif(solution, TINY)
    assert gif[:6] == b"GIF89a" and not cached
    assert seen[0].headers["authorization"] == "Bearer t0ken"
    assert seen[0].url.path == "/v1/replay"
    assert replays.gif(solution, TINY) == (gif, True) and len(seen) == 1
    assert 0 < connection.ttl(replay_key(solution, TINY)) <= settings.result_ttl
    with pytest.raises(ReplayRefused, match="no camera 'side'"):
        replays.gif(solution, ReplayParams(fps=1, seconds=1, camera="side"))


def test_drawn_in_process_without_a_renderer(redis_url, connection, solution):
    replays = Replays(connection, Settings(redis_url=redis_url))
    gif, cached = replays.gif(solution, TINY)
    assert gif[:6] == b"GIF89a" and not cached
    with pytest.raises(ReplayRefused, match="camera: preset 'fridges' has no camera 'side'"):
        replays.gif(solution, ReplayParams(fps=1, seconds=1, camera="side"))


def test_an_unreachable_renderer_is_unavailable(redis_url, connection, solution):
    url = f"http://127.0.0.1:{free_port()}"
    replays = Replays(connection, Settings(redis_url=redis_url, renderer_url=url))
    with pytest.raises(RendererUnavailable, match=f"renderer at {url}"):
        replays.gif(solution, TINY)


def test_limits_and_keys(solution):
    with pytest.raises(ReplayRefused, match=r"frames .* 600 exceeds the limit 300"):
        ReplayParams(fps=30, seconds=20).check()
    with pytest.raises(ReplayRefused, match="width 900 exceeds the limit 800"):
        ReplayParams(width=900).check()
    ReplayParams().check()
    assert replay_key(solution, TINY) == replay_key(one_fridge_solution(), TINY)
    assert replay_key(solution, TINY) != replay_key(solution, ReplayParams(fps=3, seconds=1))
    moved = solution.model_copy(deep=True)
    moved.segments[0].base[0] = (0.0, 0.0, 0.0)
    assert replay_key(moved, TINY) != replay_key(solution, TINY)
