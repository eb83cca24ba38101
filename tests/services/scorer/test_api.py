"""The scorer service: round trip, 422s, model info, preparing ahead, and HttpScorer
against the app."""

from __future__ import annotations

import httpx
import pytest
from fastapi.testclient import TestClient

from services.planner.remote_scorer import HttpScorer, ScorerRejected, ScorerUnavailable
from services.scorer.api import create_app
from services.scorer.settings import Settings
from shared.schemas import TaskPlan
from tests.builders import one_fridge_problem

PLANS = [
    "pick(tomato1) place(tomato1, fridge1::space1)",
    "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)",
]


@pytest.fixture(scope="module")
def app(loadable):
    path, _ = loadable
    return create_app(Settings(model_path=path, device="cpu", max_plans=4))


@pytest.fixture(scope="module")
def client(app):
    return TestClient(app)


def _body(plans=PLANS):
    return {"problem": one_fridge_problem(0.0).model_dump(mode="json"), "plans": plans}


def test_score_round_trip(client):
    r = client.post("/v1/score", json=_body())
    assert r.status_code == 200, r.text
    data = r.json()
    assert len(data["scores"]) == 2 and all(0 <= s <= 1 for s in data["scores"])
    assert data["model_id"].startswith("tiny@")
    assert set(data["timings"]) == {"images_s", "encode_s", "plans_s", "total_s", "prepared"}


def test_probes_model_and_metrics(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    assert client.get("/readyz").status_code == 200
    info = client.get("/v1/model").json()
    assert info["config"]["d_model"] == 32 and "accuracy" in info["metrics"]
    # the tiny model's calibration, fitted when its training ended
    fitted = info["progress"]["calibration"]
    assert info["calibration"] == {k: fitted[k] for k in ("scale", "bias", "problems", "plans")}
    assert info["calibration"]["plans"] == info["progress"]["train"]["plans"]
    assert "pigi_scorer_requests" in client.get("/metrics").text
    assert "/v1/score" in client.get("/openapi.json").json()["paths"]


def test_not_ready_without_model():
    c = TestClient(create_app(Settings(model_path=None)))
    assert c.get("/healthz").status_code == 200
    assert c.get("/readyz").status_code == 503


@pytest.mark.parametrize(
    ("plans", "needle"),
    [
        (["pick(banana9) place(banana9, table1)"], "banana9"),
        (["jump(tomato1)"], "jump"),
        (PLANS * 3, "max_plans"),
    ],
)
def test_bad_input_is_422_naming_it(client, plans, needle):
    r = client.post("/v1/score", json=_body(plans))
    assert r.status_code == 422
    assert needle in str(r.json()["detail"])


def test_too_many_objects(loadable):
    path, _ = loadable
    c = TestClient(create_app(Settings(model_path=path, device="cpu", max_objects=2)))
    r = c.post("/v1/score", json=_body())
    assert r.status_code == 422 and "max_objects" in r.json()["detail"]


def test_http_scorer_against_app(app, client):
    scorer = HttpScorer("http://scorer", transport=httpx.WSGITransport(app=_wsgi(app)))
    problem = one_fridge_problem(0.0)
    plans = [TaskPlan.parse(p) for p in PLANS]
    scores = scorer.score(problem, plans)
    direct = client.post("/v1/score", json=_body()).json()["scores"]
    assert scorer.name == "pigi" and scores == direct
    with pytest.raises(ScorerRejected, match="banana9"):
        scorer.score(problem, [TaskPlan.parse("pick(banana9) place(banana9, table1)")])


def test_prepare_then_score_is_the_plans_alone(loadable):
    path, _ = loadable
    app = create_app(Settings(model_path=path, device="cpu"))
    c = TestClient(app)
    first = c.post("/v1/prepare", json={"problem": _body()["problem"]})
    assert first.status_code == 200, first.text
    assert not first.json()["cached"] and first.json()["model_id"].startswith("tiny@")
    assert c.post("/v1/prepare", json={"problem": _body()["problem"]}).json()["cached"]
    scored = c.post("/v1/score", json=_body()).json()
    assert scored["timings"]["prepared"]
    plain = TestClient(create_app(Settings(model_path=path, device="cpu")))
    unprepared = plain.post("/v1/score", json=_body()).json()
    assert not unprepared["timings"]["prepared"]
    assert scored["scores"] == unprepared["scores"]


def test_prepare_refuses_too_many_objects(loadable):
    path, _ = loadable
    c = TestClient(create_app(Settings(model_path=path, device="cpu", max_objects=2)))
    r = c.post("/v1/prepare", json={"problem": _body()["problem"]})
    assert r.status_code == 422 and "max_objects" in r.json()["detail"]


def test_http_scorer_prepares_then_scores(app, client):
    scorer = HttpScorer("http://scorer", transport=httpx.WSGITransport(app=_wsgi(app)))
    problem = one_fridge_problem(0.0)
    answer = scorer.prepare(problem)
    assert answer is not None and answer.images_s >= 0
    scores = scorer.score(problem, [TaskPlan.parse(p) for p in PLANS])
    assert scorer.last.timings.prepared
    assert scores == client.post("/v1/score", json=_body()).json()["scores"]


def test_http_scorer_unavailable():
    scorer = HttpScorer("http://127.0.0.1:9", timeout=0.5, retries=1, backoff=0.01)
    assert scorer.prepare(one_fridge_problem(0.0)) is None  # a hint only: no error
    with pytest.raises(ScorerUnavailable, match="unavailable"):
        scorer.score(one_fridge_problem(0.0), [TaskPlan.parse(PLANS[0])])


def _wsgi(app):
    """A WSGI callable that forwards to the ASGI app through TestClient (sync transport)."""
    client = TestClient(app)

    def wsgi(environ, start_response):
        length = int(environ.get("CONTENT_LENGTH") or 0)
        body = environ["wsgi.input"].read(length) if length else b""
        headers = {
            k[5:].replace("_", "-").lower(): v for k, v in environ.items() if k.startswith("HTTP_")
        }
        if environ.get("CONTENT_TYPE"):
            headers["content-type"] = environ["CONTENT_TYPE"]
        r = client.request(
            environ["REQUEST_METHOD"], environ["PATH_INFO"], content=body, headers=headers
        )
        start_response(f"{r.status_code} {r.reason_phrase}", list(r.headers.items()))
        return [r.content]

    return wsgi


def test_a_problem_seen_by_other_cameras_than_the_models_is_422(client):
    """A Kitchens problem (7 views per object) against a Fridges model (1 view): a clear
    refusal naming the problem set, not a shape error inside the model."""
    from services.planner.problems import generate_problem

    problem = generate_problem("counter-to-storage", 3)
    body = {"problem": problem.model_dump(mode="json"), "plans": []}
    body["plans"] = [f"pick({problem.goal[0].args[0]}) place({problem.goal[0].args[0]}, "
                     f"{problem.goal[0].args[1]})"]  # fmt: skip
    for path in ("/v1/score", "/v1/prepare"):
        payload = body if path == "/v1/score" else {"problem": body["problem"]}
        r = client.post(path, json=payload)
        assert r.status_code == 422, r.text
        assert "problem.problem_set" in r.json()["detail"] and "views" in r.json()["detail"]


def test_threads_sets_torchs_pool_and_refuses_zero(monkeypatch):
    """`PIGI_SCORER_THREADS` sizes torch's CPU pool when the app is made (one thread where
    the scorer shares its cores with planner workers); 0 is refused naming the field."""
    import pydantic
    import torch

    before = torch.get_num_threads()
    wanted = 3 if before != 3 else 2
    monkeypatch.setenv("PIGI_SCORER_THREADS", str(wanted))
    try:
        create_app(Settings(model_path=None))
        assert torch.get_num_threads() == wanted
    finally:
        torch.set_num_threads(before)
    monkeypatch.setenv("PIGI_SCORER_THREADS", "0")
    with pytest.raises(pydantic.ValidationError, match="threads"):
        Settings()
