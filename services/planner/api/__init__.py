"""The planner as an HTTP service over a job queue: `create_app(settings)`, `serve`.

Planning takes seconds to minutes, so requests do not plan: `POST /v1/jobs` enqueues a job
on Redis (rq, JSON payloads) and answers 202 with its id; workers
(`services.planner.worker`) run it; `GET /v1/jobs/{id}` reports state, progress and, once
finished, the Solution. See docs/service.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fastapi import FastAPI

    from services.planner.api.settings import Settings


def create_app(settings: Settings | None = None) -> FastAPI:
    from services.planner.api.app import create_app as create

    return create(settings)


def serve(settings: Settings | None = None, host: str = "127.0.0.1", port: int = 8002) -> None:
    """Run the planner API with uvicorn until interrupted."""
    import uvicorn

    uvicorn.run(create_app(settings), host=host, port=port, log_level="warning")
