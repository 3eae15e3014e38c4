"""Alembic: ``upgrade head`` on an empty SQLite file creates every table; the store runs it at open."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic import command
from alembic.config import Config
from sqlalchemy import create_engine, inspect

from retamp.settings import Settings
from services.dataset import DatasetStore
from services.dataset.migrate import current_revision, head_revision, upgrade
from services.dataset.tables import TABLES

REPO = Path(__file__).resolve().parents[3]
EXPECTED = {t.name for t in TABLES.values()} | {"alembic_version"}


def _tables(url: str) -> set[str]:
    engine = create_engine(url)
    try:
        return set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_alembic_upgrade_head_from_the_command_configuration(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    db = tmp_path / "empty.sqlite"
    db.touch()
    url = f"sqlite:///{db}"
    monkeypatch.setenv("RETAMP_DATABASE_URL", url)
    cfg = Config(str(REPO / "alembic.ini"))
    command.upgrade(cfg, "head")
    assert _tables(url) == EXPECTED
    assert {"configurations", "plans", "jobs", "files", "models", "datasets", "splits"} <= EXPECTED
    command.downgrade(cfg, "base")
    assert _tables(url) == {"alembic_version"}


def test_the_store_upgrades_at_open_and_a_second_upgrade_is_a_no_op(tmp_path: Path) -> None:
    with DatasetStore(Settings(data=tmp_path, database_url=None)) as store:
        assert _tables(store.url) == EXPECTED
        assert current_revision(store.index.engine) == head_revision()
        upgrade(store.index.engine)
        assert current_revision(store.index.engine) == head_revision()
    with DatasetStore(Settings(data=tmp_path, database_url=None)) as again:
        assert again.count_plans() == 0
