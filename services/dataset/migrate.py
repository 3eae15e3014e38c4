"""Alembic migrations of the index, run programmatically (``alembic upgrade head`` at open)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine, text

from services.dataset.db import writer
from services.dataset.errors import DatasetError

MIGRATIONS_DIR = Path(__file__).resolve().parents[2] / "migrations"
PG_LOCK_KEY = 0x7265_7461_6D70  # "retamp": one advisory lock serialises concurrent upgrades


def alembic_config() -> Config:
    if not (MIGRATIONS_DIR / "env.py").exists():
        raise DatasetError(f"migrations not found at {MIGRATIONS_DIR}; run retamp from its source tree")
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    return cfg


def head_revision() -> str | None:
    return ScriptDirectory.from_config(alembic_config()).get_current_head()


def current_revision(engine: Engine) -> str | None:
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def upgrade(engine: Engine) -> None:
    """Bring the index at ``engine`` to the head revision (a no-op when it is there)."""
    head = head_revision()
    if current_revision(engine) == head:
        return
    cfg = alembic_config()
    with writer(engine).begin() as conn:
        if conn.dialect.name == "postgresql":
            conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": PG_LOCK_KEY})
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "head")
