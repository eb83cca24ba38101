"""The scorer with a model: the object and shape limits it shares with the renderer, and
the bearer token it sends the renderer."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from services.scorer.api import create_app
from services.scorer.settings import Settings
from tests.builders import one_fridge_problem


@pytest.fixture(autouse=True)
def _no_token_in_the_environment(monkeypatch):
    monkeypatch.delenv("PIGI_API_TOKEN", raising=False)


def _crowded(n_bodies: int, shapes_each: int = 1) -> dict:
    """The one-fridge problem with extra tables standing where the first does."""
    problem = one_fridge_problem().model_dump(mode="json")
    table = problem["scene"]["bodies"][0]
    shapes = (table["shapes"] * shapes_each)[:shapes_each]
    extra = [{**table, "name": f"extra{i}", "shapes": shapes} for i in range(n_bodies)]
    problem["scene"]["bodies"] += extra
    return problem


def test_object_and_shape_limits(loadable):
    path, _ = loadable
    client = TestClient(create_app(Settings(model_path=path, device="cpu")))
    plans = ["pick(tomato1) place(tomato1, fridge1::space1)"]
    reply = client.post("/v1/score", json={"problem": _crowded(130), "plans": plans})
    assert reply.status_code == 422
    assert reply.json()["detail"] == (
        "problem.scene: number of objects 135 exceeds the limit max_objects=128"
    )
    reply = client.post("/v1/score", json={"problem": _crowded(8, 150), "plans": plans})
    assert reply.status_code == 422 and "max_shapes=1024" in reply.json()["detail"]
    reply = client.post("/v1/score", json={"problem": _crowded(3), "plans": plans})
    assert reply.status_code == 200, reply.text


def test_the_renderer_client_sends_the_token(loadable):
    path, _ = loadable
    settings = Settings(
        model_path=path, device="cpu", renderer_url="http://renderer:8003", api_token="tok"
    )
    images = create_app(settings).state.scorer.images
    assert images.client.headers["authorization"] == "Bearer tok"
    settings = Settings(model_path=path, device="cpu", renderer_url="http://renderer:8003")
    assert "authorization" not in create_app(settings).state.scorer.images.client.headers
