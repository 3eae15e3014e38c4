"""The one settings object (environment prefix ``RETAMP_``)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Runtime settings; every field can be set as ``RETAMP_<NAME>`` in the environment."""

    model_config = SettingsConfigDict(env_prefix="RETAMP_", extra="ignore")

    data: Path = Field(default=Path("./data"), description="data root: Parquet files and the index")
    environment: str = Field(default="development", description="development | production")
    feasibility_tries: int = Field(default=200, ge=1, description="resampling tries per scene")
    database_url: str | None = Field(
        default=None, description="SQL index URL; default sqlite:///{data}/index.sqlite"
    )


def get_settings(**overrides: object) -> Settings:
    """A fresh settings object read from the environment, with explicit overrides on top."""
    return Settings(**overrides)  # type: ignore[arg-type]
