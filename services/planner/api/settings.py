"""Planner service settings, from the environment (prefix `PIGI_PLANNER_`; Redis from
`PIGI_REDIS_URL`, shared by the API and the workers)."""

from __future__ import annotations

from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PIGI_PLANNER_", populate_by_name=True)

    redis_url: str = Field(
        "redis://127.0.0.1:6379/0",
        validation_alias=AliasChoices("redis_url", "PIGI_REDIS_URL", "PIGI_PLANNER_REDIS_URL"),
    )
    queue: str = "planner"
    # `pigi` jobs score through this service; unset, they fall back to baseline order and
    # say so (`scorer_unavailable`), exactly as an unreachable scorer does.
    scorer_url: str | None = None
    scorer_timeout: float = Field(30.0, gt=0)
    scorer_retries: int = Field(2, ge=0)
    job_timeout: int = Field(900, ge=1)  # seconds a job may run before rq stops it
    result_ttl: int = Field(86400, ge=1)  # how long finished jobs (and solutions) are kept
    failure_ttl: int = Field(86400, ge=1)
    max_queued: int = Field(1000, ge=1)  # more waiting jobs than this: 503, come back later
    max_k: int = Field(1000, ge=1)
    max_seconds: float = Field(600.0, gt=0)  # the most `options.max_seconds` may ask for
    list_limit: int = Field(100, ge=1)
