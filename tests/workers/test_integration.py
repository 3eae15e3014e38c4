"""Jobs on real worker processes (``retamp worker``) with the broker on Redis and the index on PostgreSQL."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from retamp.settings import Settings
from tests.workers.conftest import JOBS_REDIS_URL, TOKEN, Worker, empty_redis
from workers.app import create_celery

AUTH = {"Authorization": f"Bearer {TOKEN}"}
TINY = {"drops": 1, "plans": 1, "depth": 1, "seed": 1, "budget_s": 2.0}
SAMPLED = {"family": "random", "robots": 1, "objects": 1}


@pytest.fixture
def redis_url() -> Iterator[str]:
    yield from empty_redis(JOBS_REDIS_URL)


def wait_for(predicate: Callable[[], Any], timeout_s: float, what: str) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def wait_for_workers(settings: Settings, n: int) -> None:
    control = create_celery(settings).control
    wait_for(lambda: len(control.ping(timeout=1.0)) >= n, 90, f"{n} workers to answer a ping")


def finished(client: TestClient, job_id: str) -> dict[str, Any] | None:
    job: dict[str, Any] = client.get(f"/jobs/{job_id}").json()
    return job if job["state"] not in ("queued", "running") else None


def test_a_job_on_a_real_worker_finishes_and_a_resubmission_adds_no_rows(
    production: Settings, start_worker: Worker
) -> None:
    start_worker()
    with TestClient(create_app(production)) as client:
        assert client.get("/readyz").json() == {"status": "ready", "index": "ok", "broker": "ok"}
        scene = client.post("/scenes", json={**SAMPLED, "seed": 1}, headers=AUTH).json()
        body = {"scene_id": scene["id"], **TINY}
        submitted = client.post("/jobs", json=body, headers=AUTH)
        assert submitted.status_code == 202
        wait_for_workers(production, 1)
        job = wait_for(lambda: finished(client, submitted.json()["id"]), 120, "the job to finish")
        assert job["state"] == "done" and job["done"] == job["total"] == 2, job
        stats = client.get("/stats").json()
        assert stats["plans"] >= 1
        again = client.post("/jobs", json=body, headers=AUTH).json()
        assert again["id"] == job["id"] and again["state"] == "done"
        time.sleep(1.0)
        assert client.get("/stats").json() == stats


def test_two_workers_share_one_job_and_cancel_stops_its_pending_units(
    production: Settings, start_worker: Worker, tmp_path: Path
) -> None:
    start_worker(), start_worker()
    wait_for_workers(production, 2)
    with TestClient(create_app(production)) as client:
        shared = client.post("/jobs", json={**SAMPLED, **TINY, "configs": 4}, headers=AUTH).json()
        job = wait_for(lambda: finished(client, shared["id"]), 150, "the shared job to finish")
        assert job["state"] == "done" and job["done"] == job["total"] == 8, job
        logs = [p.read_text() for p in sorted(tmp_path.glob("worker-*.log"))]
        planned_a_root = ["retamp.root_unit" in log or "retamp.start_job" in log for log in logs]  # start: root 0
        assert len(logs) == 2 and all(planned_a_root), "one worker planned every root configuration"

        long = client.post("/jobs", json={**SAMPLED, **TINY, "configs": 8, "seed": 2}, headers=AUTH).json()
        wait_for(lambda: client.get(f"/jobs/{long['id']}").json()["done"] >= 1, 90, "the first unit")
        assert client.post(f"/jobs/{long['id']}/cancel", headers=AUTH).json()["state"] == "cancelled"
        time.sleep(3.0)  # the units already running finish; the pending ones do nothing
        settled = client.get("/stats").json()["plans"]
        time.sleep(3.0)
        after = client.get(f"/jobs/{long['id']}").json()
        assert client.get("/stats").json()["plans"] == settled
        assert after["state"] == "cancelled" and after["done"] < after["total"] == 16, after
