"""The API in process: SQLite in ``tmp_path``; work sent to a recorder, or run eagerly by the Celery app."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from retamp.settings import Settings
from workers.app import create_celery
from workers.dispatch import CeleryDispatcher

TOKEN = "test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
TINY_JOB = {"drops": 1, "plans": 1, "depth": 1, "seed": 1, "budget_s": 2.0}
TINY_SCENE = {"family": "random", "seed": 1, "robots": 1, "objects": 1}


class Recorder:
    """A dispatcher that only records what it was asked to send."""

    def __init__(self) -> None:
        self.sent: list[tuple[str, tuple[object, ...]]] = []

    def submit(self, name: str, *args: object) -> None:
        self.sent.append((name, args))

    def check(self) -> None:
        return None


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(data=tmp_path / "data", api_token=TOKEN)


@pytest.fixture
def recorder() -> Recorder:
    return Recorder()


@pytest.fixture
def client(settings: Settings, recorder: Recorder) -> Iterator[TestClient]:
    """Jobs are stored and recorded, not run."""
    with TestClient(create_app(settings, recorder)) as c:
        yield c


@pytest.fixture
def eager_client(settings: Settings) -> Iterator[TestClient]:
    """Jobs run to the end inside the request that submits them (the worker's task code, eagerly)."""
    celery = create_celery(settings, eager=True)
    with TestClient(create_app(settings, CeleryDispatcher(celery))) as c:
        yield c
    celery.close_store()


def scene_id(client: TestClient) -> str:
    r = client.post("/scenes", json=TINY_SCENE, headers=AUTH)
    assert r.status_code in (200, 201), r.text
    return str(r.json()["id"])
