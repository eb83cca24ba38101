"""The scorer as an HTTP service: `create_app(settings)` builds it, `serve` runs it.

POST /v1/score takes a problem and task plan skeletons and returns one feasibility score
per plan, the model id and timings; POST /v1/prepare makes a problem's images and object
encodings ahead and keeps them (the planner sends it as K* starts, so the score request
that follows is the plans alone); GET /v1/model describes the loaded checkpoint.
Requests beyond the limits (`max_plans`; `max_objects` and `max_shapes`, the renderer's
too), plans that do not parse, name an unknown action or an object not in the problem are
refused with a 422 that names the culprit. services.api_guard adds the optional bearer
token (sent on to the renderer as well), the body limit and JSON error bodies.
"""

from __future__ import annotations

import time
from pathlib import Path

import uvicorn
from fastapi import FastAPI, HTTPException, Response
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Histogram,
    generate_latest,
)

from services.api_guard import guard
from services.auth import bearer_headers
from services.scorer.features import UnknownName, UnsupportedProblem
from services.scorer.prepared import OnceCache
from services.scorer.settings import Settings
from shared.schemas import TaskPlan
from shared.schemas.limits import scene_over_limit
from shared.schemas.scoring import (
    ModelInfo,
    PrepareRequest,
    PrepareResponse,
    ScoreRequest,
    ScoreResponse,
    ScoreTimings,
)


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "pigi_scorer_requests", "Score requests", ["outcome"], registry=self.registry
        )
        self.plans = Counter("pigi_scorer_plans", "Plans scored", registry=self.registry)
        self.seconds = Histogram(
            "pigi_scorer_score_seconds", "Time to score a request", registry=self.registry
        )


def _model_id(path: Path) -> str:
    from services.scorer.checkpoint import checkpoint_sha256

    return f"{path.stem}@{checkpoint_sha256(path)[:12]}"


def create_app(settings: Settings | None = None) -> FastAPI:
    """A scorer app with its own model (loaded from settings.model_path) and metrics."""
    from services.scorer.checkpoint import load_model
    from services.scorer.inference import HttpImages, Scorer
    from services.scorer.train import pick_device

    settings = settings or Settings()
    metrics = Metrics()
    app = FastAPI(title="pigi scorer", version="1", description=__doc__)
    app.state.settings, app.state.metrics = settings, metrics
    app.state.scorer = app.state.blob = app.state.model_id = None
    guard(app, settings)
    if settings.threads is not None:
        import torch

        torch.set_num_threads(settings.threads)
    if settings.model_path is not None:
        device = pick_device(settings.device)
        model, blob = load_model(settings.model_path, device)
        images = None
        if settings.renderer_url:
            images = HttpImages(
                settings.renderer_url, model.config.crop_size, settings.renderer_timeout
            )
            images.client.headers.update(bearer_headers(settings.token()))
        app.state.scorer = Scorer(
            model=model,
            images=images,
            device=device,
            prepared=OnceCache(settings.prepared_entries),
        )
        app.state.blob = blob
        app.state.model_id = _model_id(Path(settings.model_path))

    def scorer():
        if app.state.scorer is None:
            raise HTTPException(503, "no model loaded (set PIGI_SCORER_MODEL_PATH)")
        return app.state.scorer

    @app.get("/healthz")
    def healthz() -> dict:
        return {"status": "ok"}

    @app.get("/readyz")
    def readyz() -> dict:
        scorer()
        return {"status": "ready", "model_id": app.state.model_id}

    @app.get("/metrics")
    def metrics_endpoint() -> Response:
        return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)

    @app.get("/v1/model", response_model=ModelInfo)
    def model_info() -> ModelInfo:
        s = scorer()
        progress = dict(app.state.blob.get("progress", {}))
        progress.pop("history", None)
        return ModelInfo(
            model_id=app.state.model_id,
            device=str(s.device),
            config=app.state.blob["config"],
            metrics=progress.get("metrics", {}),
            progress=progress,
            calibration=app.state.blob.get("calibration"),
        )

    def refuse(message: str):
        metrics.requests.labels("refused").inc()
        raise HTTPException(422, message)

    def known_objects(problem) -> set[str]:
        over = scene_over_limit(problem.scene, settings.max_objects, settings.max_shapes)
        if over is not None:
            refuse(f"problem.scene: {over}")
        return problem.scene.object_names()

    @app.post("/v1/prepare", response_model=PrepareResponse)
    def prepare(request: PrepareRequest) -> PrepareResponse:
        s = scorer()
        known_objects(request.problem)
        try:
            prepared, made = s.prepared_for(request.problem)
        except UnsupportedProblem as err:
            refuse(str(err))
        except Exception as err:  # the renderer service failed or is unreachable
            metrics.requests.labels("error").inc()
            raise HTTPException(502, f"cannot obtain images: {err}") from None
        return PrepareResponse(
            model_id=app.state.model_id,
            images_s=prepared.images_s,
            encode_s=prepared.encode_s,
            cached=not made,
        )

    @app.post("/v1/score", response_model=ScoreResponse)
    def score(request: ScoreRequest) -> ScoreResponse:
        s = scorer()
        if len(request.plans) > settings.max_plans:
            refuse(f"number of plans {len(request.plans)} exceeds max_plans={settings.max_plans}")
        known = known_objects(request.problem)
        plans = []
        for i, text in enumerate(request.plans):
            try:
                plan = TaskPlan.parse(text)
            except ValueError as err:
                refuse(f"plans[{i}]: {err}")
            if not plan.actions:
                refuse(f"plans[{i}]: no actions in {text!r}")
            for action in plan.actions:
                for arg in action.args:
                    if arg not in known:
                        refuse(f"plans[{i}]: {action} names {arg!r}, not an object here")
            plans.append(plan)
        start = time.perf_counter()
        try:
            scores, t = s.score_timed(request.problem, plans)
        except (UnknownName, UnsupportedProblem) as err:
            refuse(str(err))
        except Exception as err:  # the renderer service failed or is unreachable
            metrics.requests.labels("error").inc()
            raise HTTPException(502, f"cannot obtain images: {err}") from None
        metrics.seconds.observe(time.perf_counter() - start)
        metrics.plans.inc(len(plans))
        metrics.requests.labels("ok").inc()
        return ScoreResponse(
            scores=scores,
            model_id=app.state.model_id,
            device=str(s.device),
            timings=ScoreTimings(
                images_s=t.images_s,
                encode_s=t.encode_s,
                plans_s=t.plans_s,
                total_s=t.total_s,
                prepared=t.prepared,
            ),
        )

    return app


def serve(settings: Settings | None = None, host: str = "127.0.0.1", port: int = 8004) -> None:
    """Run the scorer service with uvicorn until interrupted."""
    uvicorn.run(create_app(settings), host=host, port=port, log_level="warning")
