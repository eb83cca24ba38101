"""Planner service settings, from the environment (prefix `PIGI_PLANNER_`; Redis from
`PIGI_REDIS_URL`, shared by the API and the workers)."""

from __future__ import annotations

from pydantic import AliasChoices, Field
from pydantic_settings import SettingsConfigDict

from services.api_guard import GuardSettings
from shared.schemas.limits import MAX_RETRIES


class Settings(GuardSettings):
    """Also `api_token` (`PIGI_API_TOKEN`) and `max_body_bytes` (a larger body is a 413)."""

    model_config = SettingsConfigDict(env_prefix="PIGI_PLANNER_", populate_by_name=True)

    redis_url: str = Field(
        "redis://127.0.0.1:6379/0",
        validation_alias=AliasChoices("redis_url", "PIGI_REDIS_URL", "PIGI_PLANNER_REDIS_URL"),
    )
    queue: str = "planner"
    # Seconds a Redis call may wait (connecting, or for a reply): the job status read
    # runs on the event loop, so a Redis that stops answering stalls it this long at most,
    # then the read is a 503.
    redis_timeout: float = Field(5.0, gt=0)
    # `pigi` jobs score through this service; unset, they fall back to baseline order and
    # say so (`scorer_unavailable`), exactly as an unreachable scorer does.
    scorer_url: str | None = None
    scorer_timeout: float = Field(30.0, gt=0)
    # GET /v1/jobs/{id}/replay.gif draws through this renderer service (POST /v1/replay);
    # unset, the API draws it in its own process (services/planner/api/replays.py).
    renderer_url: str | None = None
    renderer_timeout: float = Field(120.0, gt=0)
    scorer_retries: int = Field(2, ge=0)
    # A job may run for its planning cap (options.max_seconds, else max_seconds below) plus
    # one task plan's refinement (the cap is checked between plans) plus this margin for
    # problem generation and start-up; then rq stops it and records it failed.
    job_timeout_margin: float = Field(60.0, ge=0)
    result_ttl: int = Field(7 * 86400, ge=1)  # how long finished jobs (and solutions) are kept
    failure_ttl: int = Field(7 * 86400, ge=1)  # ... and failed ones, with their reason
    max_queued: int = Field(1000, ge=1)  # more waiting jobs than this: 503, come back later
    max_k: int = Field(1000, ge=1)
    # The most `options.max_seconds` may ask for, and the cap of a job that sets none.
    max_seconds: float = Field(600.0, gt=0)
    list_limit: int = Field(100, ge=1)
    # Attempts more of a job whose worker died while running it (`options.retries` overrides).
    retries: int = Field(1, ge=0, le=MAX_RETRIES)
    # A worker is alive if it was heard from within this; idle ones beat every 5 s, busy
    # ones every 2 s (services.planner.worker). /readyz is 503 with none alive.
    worker_alive_seconds: float = Field(12.0, gt=0)
