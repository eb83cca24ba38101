"""The renderer service: round trips in-process and over loopback, and 422s that say why."""

from __future__ import annotations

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
