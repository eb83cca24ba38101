"""The renderer service: round trips in-process and over loopback, and 422s that say why."""

from __future__ import annotations

import io
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient
from PIL import Image

from services.renderer.api import create_app
from services.renderer.encode import npz_arrays, png_array, unb64
from services.renderer.settings import Settings

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(max_width=800))) as c:
        yield c


@pytest.fixture(scope="module")
def scene_json(open_problem) -> dict:
    return json.loads(open_problem.scene.model_dump_json())


def test_health_ready_docs(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    assert client.get("/readyz").json()["status"] == "ready"
    assert client.get("/docs").status_code == 200
    assert "/v1/render" in client.get("/openapi.json").json()["paths"]


def test_render_png_round_trip(client, scene_json):
    reply = client.post("/v1/render", json={"scene": scene_json, "preset": "fridges"})
    assert reply.status_code == 200, reply.text
    body = reply.json()
    assert body["renderer"] == "tiny" and body["format"] == "png"
    assert set(body["objects"]) == {"tomato1", "table1", "fridge1::space1", "fridge1::door1"}
    door = body["objects"]["fridge1::door1"]
    assert door["kind"] == "door" and door["segment"] == [{"body_id": 1, "link_index": 0}]
    assert door["visible"] == [True]
    crop = png_array(unb64(door["crops"][0]))
    assert crop.shape == (64, 64, 3)
    metrics = client.get("/metrics").text
    assert 'pigi_renderer_requests_total{outcome="ok"}' in metrics


def test_a_scene_without_bodies_renders_its_bounds(client, scene_json):
    """Found by the schema fuzz test: the preset framed no spheres at all and the service
    answered 500. An empty scene gets a camera on its bounds and no objects."""
    empty = {**scene_json, "bodies": [], "regions": []}
    reply = client.post("/v1/render", json={"scene": empty, "preset": "fridges"})
    assert reply.status_code == 200, reply.text
    body = reply.json()
    assert body["objects"] == {} and len(body["cameras"]) == 1


def test_render_problem_as_npz_with_explicit_camera(client, open_problem):
    camera = {"position": [-1.5, 0.0, 1.5], "target": [0.3, 0.0, 0.8], "width": 160, "height": 120}
    reply = client.post(
        "/v1/render",
        json={
            "problem": json.loads(open_problem.model_dump_json()),
            "cameras": [camera],
            "format": "npz",
            "crop_size": 32,
        },
    )
    assert reply.status_code == 200, reply.text
    arrays = npz_arrays(unb64(reply.json()["npz"]))
    assert arrays["tomato1"].shape == (1, 32, 32, 3) and arrays["tomato1"].dtype == np.uint8


def test_a_kitchens_problem_gets_its_preset_and_close_ups_on_its_goal(client):
    from services.planner.problems import generate_problem

    problem = generate_problem("counter-to-pot", 4)
    reply = client.post(
        "/v1/render", json={"problem": json.loads(problem.model_dump_json()), "crop_size": 16}
    )
    assert reply.status_code == 200, reply.text
    cameras = [c["name"] for c in reply.json()["cameras"]]
    assert cameras[:5] == ["centre", "row1", "row2", "row3", "row4"]
    assert cameras[5] == f"close-{problem.goal[0].args[1]}"


def test_over_limit_resolution_names_the_limit(client, scene_json):
    camera = {"position": [-1.5, 0.0, 1.5], "target": [0.3, 0.0, 0.8], "width": 1000}
    reply = client.post("/v1/render", json={"scene": scene_json, "cameras": [camera]})
    assert reply.status_code == 422 and "max_width" in reply.json()["detail"]


def test_invalid_scene_names_the_field(client, scene_json):
    bad = json.loads(json.dumps(scene_json))
    bad["bodies"][0]["name"] = "Not A Name"
    reply = client.post("/v1/render", json={"scene": bad})
    assert reply.status_code == 422
    locs = [err["loc"] for err in reply.json()["detail"]]
    assert ["body", "scene", "bodies", 0, "name"] in locs


def test_unknown_preset_is_422(client, scene_json):
    reply = client.post("/v1/render", json={"scene": scene_json, "preset": "attic"})
    assert reply.status_code == 422 and "attic" in reply.json()["detail"]


@pytest.fixture(scope="module")
def solution_json() -> dict:
    from tests.builders import one_fridge_solution

    return json.loads(one_fridge_solution().model_dump_json())


def test_replay_answers_a_gif(client, solution_json):
    body = {"solution": solution_json, "width": 64, "height": 48, "fps": 2, "seconds": 2}
    reply = client.post("/v1/replay", json=body)
    assert reply.status_code == 200, reply.text
    assert reply.headers["content-type"] == "image/gif"
    assert reply.headers["x-replay-frames"] == "4" and reply.headers["x-replay-valid"] == "true"
    gif = Image.open(io.BytesIO(reply.content))
    assert gif.format == "GIF" and gif.size == (64, 48)
    assert 'pigi_renderer_replays_total{outcome="ok"}' in client.get("/metrics").text
    assert "/v1/replay" in client.get("/openapi.json").json()["paths"]


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"fps": 0}, ["body", "fps"]),
        ({"seconds": -1}, ["body", "seconds"]),
        ({"width": 4}, ["body", "width"]),
        ({"camera": {"position": [0, 0, 1], "target": [0, 0, 1]}}, ["body", "camera"]),
        ({"solution": None}, ["body", "solution"]),
        ({"colour": "red"}, ["body", "colour"]),
    ],
)
def test_replay_refuses_a_bad_field_by_name(client, solution_json, change, named):
    reply = client.post("/v1/replay", json={"solution": solution_json, **change})
    assert reply.status_code == 422, reply.text
    locs = [err["loc"][:2] for err in reply.json()["detail"]]
    assert named in locs


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (
            {"fps": 10, "seconds": 3},
            "frames (fps 10 x seconds 3) 30 exceeds the limit max_replay_frames=20",
        ),
        ({"width": 200, "seconds": 1}, "width 200 exceeds the limit max_replay_width=160"),
        ({"height": 500, "seconds": 1}, "height 500 exceeds the limit max_replay_height=120"),
        ({"camera": "side", "seconds": 1}, "camera: preset 'fridges' has no camera 'side'"),
        ({"preset": "attic", "seconds": 1}, "preset: unknown camera preset 'attic'"),
    ],
)
def test_replay_over_a_limit_names_it(solution_json, change, says):
    settings = Settings(max_replay_frames=20, max_replay_width=160, max_replay_height=120)
    with TestClient(create_app(settings)) as small:
        body = {"solution": solution_json, "width": 64, "height": 48, **change}
        reply = small.post("/v1/replay", json=body)
    assert reply.status_code == 422, reply.text
    assert says in reply.json()["detail"]


def test_replay_is_guarded_by_the_token(solution_json):
    with TestClient(create_app(Settings(api_token="s3cret"))) as guarded:
        body = {"solution": solution_json, "width": 32, "height": 24, "fps": 1, "seconds": 1}
        assert guarded.post("/v1/replay", json=body).status_code == 401
        ok = guarded.post("/v1/replay", json=body, headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 200 and ok.content[:6] == b"GIF89a"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_real_server_on_loopback(scene_json):
    port = free_port()
    env = {**os.environ, "PIGI_RENDERER_CROP_SIZE": "48"}
    process = subprocess.Popen(
        [sys.executable, "-m", "services.cli.main", "serve", "renderer", "--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                if httpx.get(f"{url}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert process.poll() is None, process.stderr.read().decode()
            assert time.monotonic() < deadline, "server did not come up"
            time.sleep(0.1)
        reply = httpx.post(f"{url}/v1/render", json={"scene": scene_json}, timeout=30)
        assert reply.status_code == 200, reply.text
        crop = png_array(unb64(reply.json()["objects"]["tomato1"]["crops"][0]))
        assert crop.shape == (48, 48, 3)
    finally:
        process.terminate()
        process.wait(timeout=10)
