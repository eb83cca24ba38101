"""Scorer service settings, from the environment (prefix `PIGI_SCORER_`)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PIGI_SCORER_", protected_namespaces=())

    model_path: Path | None = None  # the checkpoint; /readyz fails until one is loaded
    renderer_url: str | None = None  # fetch crops from the renderer service, else in-process
    renderer_timeout: float = Field(30.0, gt=0)
    device: str = "auto"  # "auto": CUDA when available, else CPU
    max_plans: int = Field(1024, ge=1)
    max_objects: int = Field(128, ge=1)
