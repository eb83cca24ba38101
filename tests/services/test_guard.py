"""Every service refuses bad input cleanly (services/api_guard.py and the shared schemas):
NaN, infinities, absurd sizes and oversized lists are 422s naming the field, oversize
bodies 413s, a missing or wrong bearer token a 401, and every error body is JSON.

In-process: the renderer as it is, the scorer without a model (the schema refuses before
a model is needed), the planner API on an unreachable Redis (nothing here reaches it).
"""

from __future__ import annotations

import json
from collections.abc import Callable

import httpx
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from services.api_guard import BearerToken
from services.client import PlannerClient, ScorerClient
from services.planner.api import create_app as planner_app
from services.planner.api.settings import Settings as PlannerSettings
from services.planner.remote_scorer import HttpScorer, ScorerRejected
from services.renderer.api import create_app as renderer_app
from services.renderer.settings import Settings as RendererSettings
from services.scorer.api import create_app as scorer_app
from services.scorer.settings import Settings as ScorerSettings
from services.stack.stack import StackConfig, free_port
from shared.schemas import TaskPlan
from shared.schemas.limits import DEFAULT_MAX_OBJECTS, DEFAULT_MAX_SHAPES, MAX_BODIES
from tests.builders import one_fridge_problem

TOKEN = "s3cret-token"
NAN, INF = float("nan"), float("inf")


def _renderer(**settings) -> FastAPI:
    return renderer_app(RendererSettings(**settings))


def _scorer(**settings) -> FastAPI:
    return scorer_app(ScorerSettings(model_path=None, **settings))


def _planner(**settings) -> FastAPI:
    return planner_app(PlannerSettings(redis_url=f"redis://127.0.0.1:{free_port()}/0", **settings))


def _problem() -> dict:
    return one_fridge_problem().model_dump(mode="json")


# service -> (app factory, the endpoint taking a problem, the request body around one)
SERVICES: dict[str, tuple[Callable[..., FastAPI], str, Callable[[dict], dict]]] = {
    "renderer": (_renderer, "/v1/render", lambda p: {"problem": p}),
    "scorer": (_scorer, "/v1/score", lambda p: {"problem": p, "plans": ["pick(tomato1)"]}),
    "planner": (_planner, "/v1/jobs", lambda p: {"problem": p}),
}


@pytest.fixture(autouse=True)
def _no_token_in_the_environment(monkeypatch):
    monkeypatch.delenv("PIGI_API_TOKEN", raising=False)


@pytest.fixture(params=sorted(SERVICES))
def service(request):
    return request.param


def _post(client: TestClient, path: str, body: dict, **headers) -> httpx.Response:
    """POST `body` as JSON written by Python, NaN and Infinity included."""
    text = json.dumps(body)
    return client.post(path, content=text, headers={"content-type": "application/json", **headers})


def _loc(reply: httpx.Response) -> list[str]:
    """The dotted locations a 422 names, its body parsed as strict JSON."""
    assert reply.status_code == 422, reply.text
    data = json.loads(reply.text, parse_constant=lambda c: pytest.fail(f"{c} in the body"))
    return [".".join(str(p) for p in e["loc"]) for e in data["detail"]]


def _with(problem: dict, path: str, value) -> dict:
    *head, last = [int(p) if p.isdigit() else p for p in path.split(".")]
    node = problem
    for part in head:
        node = node[part]
    node[last] = value
    return problem


@pytest.mark.parametrize(
    ("path", "value", "named"),
    [
        ("scene.bodies.2.pose.x", NAN, "scene.bodies.2.pose.x"),
        ("scene.bodies.2.pose.yaw", INF, "scene.bodies.2.pose.yaw"),
        ("scene.bodies.1.links.0.joint.position", -INF, "links.0.joint.position"),
        ("scene.bodies.0.shapes.0.half_extents", [1e308] * 3, "shapes.0.box.half_extents.0"),
        ("scene.robot.base.0", NAN, "scene.robot.base.0"),
    ],
)
def test_non_finite_and_absurd_geometry_is_422_naming_the_field(service, path, value, named):
    factory, endpoint, wrap = SERVICES[service]
    reply = _post(TestClient(factory()), endpoint, wrap(_with(_problem(), path, value)))
    assert any(loc.endswith(named) for loc in _loc(reply)), reply.text
    first = reply.json()["detail"][0]
    assert first["input"] in ("nan", "inf", "-inf", 1e308), first


@pytest.mark.parametrize("part", ["scene.bodies.0.shapes", "scene.bodies.1.links.0.shapes"])
def test_a_part_without_shapes_is_422(service, part):
    """Found by the fuzzing: PyBullet cannot build a body or link of no shapes (a 500 from
    the renderer, a 502 from the scorer); the schema refuses it, naming the part."""
    factory, endpoint, wrap = SERVICES[service]
    reply = _post(TestClient(factory()), endpoint, wrap(_with(_problem(), part, [])))
    assert any(loc.endswith(part) for loc in _loc(reply)), reply.text


def test_three_thousand_extra_bodies_are_422(service):
    factory, endpoint, wrap = SERVICES[service]
    problem = _problem()
    table = problem["scene"]["bodies"][0]
    problem["scene"]["bodies"] += [{**table, "name": f"extra{i}"} for i in range(3000)]
    reply = _post(TestClient(factory()), endpoint, wrap(problem))
    assert _loc(reply) == ["body.problem.scene.bodies"]
    assert f"at most {MAX_BODIES} items" in reply.json()["detail"][0]["msg"]


def _crowded(n_bodies: int, shapes_each: int = 1) -> dict:
    """The one-fridge problem with extra tables standing where the first does."""
    problem = _problem()
    table = problem["scene"]["bodies"][0]
    shapes = (table["shapes"] * shapes_each)[:shapes_each]
    extra = [{**table, "name": f"extra{i}", "shapes": shapes} for i in range(n_bodies)]
    problem["scene"]["bodies"] += extra
    return problem


def test_the_renderer_has_the_scorers_object_and_shape_limits():
    renderer, scorer = RendererSettings(), ScorerSettings()
    assert renderer.max_objects == scorer.max_objects == DEFAULT_MAX_OBJECTS
    assert renderer.max_shapes == scorer.max_shapes == DEFAULT_MAX_SHAPES
    client = TestClient(_renderer())
    # 130 more bodies: under the schema's cap, over the services' max_objects
    reply = _post(client, "/v1/render", {"problem": _crowded(130)})
    assert reply.status_code == 422
    assert "number of objects 135 exceeds the limit max_objects=128" in reply.json()["detail"]
    # 8 more bodies of 150 shapes each: few objects, over max_shapes
    reply = _post(client, "/v1/render", {"problem": _crowded(8, shapes_each=150)})
    assert reply.status_code == 422 and "max_shapes=1024" in reply.json()["detail"]


def test_error_bodies_always_encode(service):
    """Lone surrogates and NaN in refused input come back as text in a JSON 422."""
    factory, endpoint, wrap = SERVICES[service]
    problem = _with(_problem(), "problem_set", "\ud800" * 3)
    problem = _with(problem, "seed", NAN)
    reply = _post(TestClient(factory()), endpoint, wrap(problem))
    assert {"body.problem.problem_set", "body.problem.seed"} <= set(_loc(reply))
    reply.content.decode("utf-8")  # valid UTF-8 throughout
    reply = TestClient(factory()).post(
        endpoint, content=b'{"problem": "\xff\xfe"}', headers={"content-type": "application/json"}
    )
    assert 400 <= reply.status_code < 500 and "detail" in reply.json()


def test_an_unexpected_exception_is_a_json_500(service):
    app = SERVICES[service][0]()

    def boom() -> None:
        raise RuntimeError("secret internals")

    app.add_api_route("/boom", boom)
    reply = TestClient(app, raise_server_exceptions=False).get("/boom")
    assert reply.status_code == 500
    assert reply.json() == {"detail": "internal error (RuntimeError); see the service's log"}


def test_an_oversize_body_is_413(service):
    factory, endpoint, wrap = SERVICES[service]
    client = TestClient(factory(max_body_bytes=2000))
    body = json.dumps(wrap(_problem()))
    assert len(body) > 2000
    reply = client.post(endpoint, content=body, headers={"content-type": "application/json"})
    assert reply.status_code == 413
    assert reply.json() == {"detail": "request body over the limit max_body_bytes=2000"}

    def chunks():  # no Content-Length: counted as it arrives
        for i in range(0, len(body), 500):
            yield body[i : i + 500].encode()

    reply = client.post(endpoint, content=chunks(), headers={"content-type": "application/json"})
    assert reply.status_code == 413 and "max_body_bytes=2000" in reply.json()["detail"]
    # under the limit the body reaches the route intact
    reply = _post(client, endpoint, {"problem": {"seed": NAN}})
    assert reply.status_code == 422


def test_the_body_limit_setting_per_service(monkeypatch):
    monkeypatch.setenv("PIGI_RENDERER_MAX_BODY_BYTES", "1000")
    monkeypatch.setenv("PIGI_SCORER_MAX_BODY_BYTES", "2000")
    monkeypatch.setenv("PIGI_PLANNER_MAX_BODY_BYTES", "3000")
    assert RendererSettings().max_body_bytes == 1000
    assert ScorerSettings().max_body_bytes == 2000
    assert PlannerSettings().max_body_bytes == 3000


def test_render_under_the_limit_and_with_the_token_works():
    client = TestClient(_renderer(max_body_bytes=100_000, api_token=TOKEN))
    reply = client.post(
        "/v1/render",
        json={"problem": _problem(), "format": "npz"},
        headers={"Authorization": f"Bearer {TOKEN}"},
    )
    assert reply.status_code == 200, reply.text
    assert "tomato1" in reply.json()["objects"]


# --- the bearer token --------------------------------------------------------------------

PROTECTED = {
    "renderer": [("GET", "/metrics"), ("POST", "/v1/render"), ("POST", "/v1/replay")],
    "scorer": [("GET", "/metrics"), ("GET", "/v1/model"), ("POST", "/v1/score")],
    "planner": [
        ("GET", "/metrics"),
        ("POST", "/v1/jobs"),
        ("GET", "/v1/jobs"),
        ("GET", "/v1/jobs/some-id"),
        ("GET", "/v1/jobs/some-id/solution"),
        ("GET", "/v1/jobs/some-id/replay.gif"),
        ("DELETE", "/v1/jobs/some-id"),
        ("GET", "/v1/queue"),
    ],
}


def test_every_endpoint_but_the_probes_needs_the_token_when_set(service):
    client = TestClient(SERVICES[service][0](api_token=TOKEN))
    endpoints = [*PROTECTED[service], ("GET", "/docs"), ("GET", "/openapi.json")]
    for method, path in endpoints:
        for headers, problem in [
            ({}, "missing bearer token"),
            ({"Authorization": "Bearer wrong"}, "wrong bearer token"),
            ({"Authorization": f"Basic {TOKEN}"}, "missing bearer token"),
            ({"Authorization": "Bearer "}, "missing bearer token"),
        ]:
            reply = client.request(method, path, headers=headers, json={})
            assert reply.status_code == 401, (method, path, headers)
            assert problem in reply.json()["detail"]
            assert reply.headers["www-authenticate"] == "Bearer"
        reply = client.request(method, path, headers={"Authorization": f"Bearer {TOKEN}"})
        assert reply.status_code != 401, (method, path)
    assert client.get("/healthz").status_code == 200
    assert client.get("/readyz").status_code in (200, 503)  # open, ready or not


def test_the_dashboard_pages_load_without_the_token_and_open_nothing_else():
    """The pages and their assets hold no job data; the page's own API calls send it."""
    client = TestClient(_planner(api_token=TOKEN))
    for path in ("/ui", "/ui/", "/ui/jobs/some-id", "/ui/static/app.js", "/ui/static/style.css"):
        reply = client.get(path)
        assert reply.status_code == 200, path
    assert client.get("/", follow_redirects=False).headers["location"] == "/ui"
    for path in ("/uix", "/ui-static/app.js", "/v1/queue", "/v1/jobs"):
        assert client.get(path).status_code == 401, path
    gate = BearerToken(app=None, token=TOKEN, open_prefixes=("/ui",))
    assert gate._open("/ui/static/app.js") and gate._open("/healthz")
    assert not gate._open("/ui/../v1/queue") and not gate._open("/ui/static/../../v1/jobs")


def test_the_token_is_checked_before_the_body_is_read(service):
    factory, endpoint, _ = SERVICES[service]
    client = TestClient(factory(api_token=TOKEN, max_body_bytes=10))
    reply = client.post(endpoint, content=b"x" * 100)
    assert reply.status_code == 401
    auth = {"Authorization": f"Bearer {TOKEN}"}
    assert client.post(endpoint, content=b"x" * 100, headers=auth).status_code == 413


def test_no_token_is_needed_when_unset(service):
    client = TestClient(SERVICES[service][0]())
    for method, path in PROTECTED[service]:
        assert client.request(method, path, json={}).status_code != 401, (method, path)


def test_one_token_setting_for_all_three_services(monkeypatch):
    monkeypatch.setenv("PIGI_API_TOKEN", TOKEN)
    for settings in (RendererSettings(), ScorerSettings(), PlannerSettings()):
        assert settings.token() == TOKEN
        assert TOKEN not in repr(settings)  # a secret: never printed
    monkeypatch.setenv("PIGI_API_TOKEN", "")  # what compose passes when it is unset
    assert RendererSettings().token() is None and PlannerSettings().token() is None


def _recorder(seen: list[httpx.Request], status: int = 200, body: dict | None = None):
    def handle(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        return httpx.Response(status, json=body or {})

    return httpx.MockTransport(handle)


def test_clients_send_the_token(monkeypatch):
    queue = {"queue": "q", "queued": 0, "started": 0, "finished": 0, "failed": 0, "workers": 0}
    seen: list[httpx.Request] = []
    PlannerClient("http://p", transport=_recorder(seen, body=queue), token=TOKEN).queue()
    assert seen[-1].headers["authorization"] == f"Bearer {TOKEN}"
    PlannerClient("http://p", transport=_recorder(seen, body=queue)).queue()
    assert "authorization" not in seen[-1].headers
    monkeypatch.setenv("PIGI_API_TOKEN", "from-env")
    PlannerClient("http://p", transport=_recorder(seen, body=queue)).queue()
    assert seen[-1].headers["authorization"] == "Bearer from-env"
    PlannerClient("http://p", transport=_recorder(seen, body=queue), token="").queue()
    assert "authorization" not in seen[-1].headers

    scorer = HttpScorer("http://s", transport=_recorder(seen, 401), retries=0)
    with pytest.raises(ScorerRejected):  # the recorder answers 401
        scorer.score(one_fridge_problem(), [TaskPlan.parse("pick(tomato1)")])
    assert seen[-1].headers["authorization"] == "Bearer from-env"
    client = ScorerClient("http://s", transport=_recorder(seen, 401), token=TOKEN)
    with pytest.raises(Exception, match="HTTP 401"):
        client.score(one_fridge_problem(), ["pick(tomato1)"])
    assert seen[-1].headers["authorization"] == f"Bearer {TOKEN}"


def test_the_local_stack_and_compose_pass_the_token_on(monkeypatch):
    from pathlib import Path

    monkeypatch.setenv("PIGI_API_TOKEN", TOKEN)
    assert StackConfig().api_token == TOKEN
    compose = (Path(__file__).parents[2] / "docker-compose.yml").read_text()
    assert "PIGI_API_TOKEN: ${PIGI_API_TOKEN:-}" in compose
    # the planner API's port only
    assert compose.count("ports:") == 1
    assert '    ports:\n      - "8002:8002"\n' in compose.split("\n  planner-api:")[1]
