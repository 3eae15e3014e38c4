"""The one settings object (environment prefix ``RETAMP_``)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

DEVELOPMENT_TOKEN = "retamp-development-token"


class Settings(BaseSettings):
    """Runtime settings; every field can be set as ``RETAMP_<NAME>`` in the environment."""

    model_config = SettingsConfigDict(env_prefix="RETAMP_", extra="ignore")

    data: Path = Field(default=Path("./data"), description="data root: Parquet files and the index")
    environment: str = Field(default="development", description="development | production")
    feasibility_tries: int = Field(default=200, ge=1, description="resampling tries per scene")
    database_url: str | None = Field(
        default=None, description="SQL index URL; default sqlite:///{data}/index.sqlite"
    )
    broker_url: str | None = Field(
        default=None,
        description="Celery broker URL (redis://…); default a SQLite-backed broker under {data}, needing no server",
    )
    api_token: str = Field(
        default=DEVELOPMENT_TOKEN,
        description="bearer token for writes and admin operations; the default is refused outside development",
    )
    api_host: str = Field(default="127.0.0.1", description="address retamp serve binds")
    api_port: int = Field(default=8000, ge=1, le=65535, description="port retamp serve binds")
    retrain_threshold: int = Field(
        default=500, ge=1, description="new plans since the last model of a scope that trigger a refit"
    )
    requeue_after_s: float = Field(
        default=3 * 3600.0,
        gt=0,
        description="a queued or running job without progress for this long is sent again (above the 2 h hard "
        "time limit of a unit, so a unit still running is not duplicated)",
    )
    reconcile_interval_s: float = Field(
        default=60.0, gt=0, description="how often retamp serve and retamp reconcile look for such jobs"
    )
    rank_threads: int = Field(
        default=2,
        ge=1,
        le=256,
        description="torch threads of one ranking forward pass (two made it 1.6–2× faster than one on a machine "
        "with two free cores; bench/rank.py measures it)",
    )
    max_unit_attempts: int = Field(
        default=6,
        ge=1,
        description="starts of one unit (retries after errors included) before its job fails: a message whose "
        "worker is killed each time it runs is poison",
    )


def get_settings(**overrides: object) -> Settings:
    """A fresh settings object read from the environment, with explicit overrides on top."""
    return Settings(**overrides)  # type: ignore[arg-type]
