"""Integration fixtures: the index in a fresh schema of the PostgreSQL test server, the broker on Redis
(a database number of these tests' own), and real worker processes (``retamp worker``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import redis

from retamp.settings import Settings
from tests.postgres import admin_url, fresh_schema

REDIS_URL = "redis://127.0.0.1:6379/13"
JOBS_REDIS_URL = "redis://127.0.0.1:6379/12"
"""The job tests' own database: test sessions run side by side on one Redis, and each empties its own."""
TOKEN = "integration-token"


@pytest.fixture(scope="session")
def postgres_admin_url() -> str:
    return admin_url()


@pytest.fixture
def postgres_url(postgres_admin_url: str) -> Iterator[str]:
    with fresh_schema(postgres_admin_url) as url:
        yield url


def empty_redis(url: str) -> Iterator[str]:
    """The Redis database of ``url``, emptied before and after (no other tests may use it)."""
    client = redis.Redis.from_url(url)
    try:
        client.ping()
    except redis.ConnectionError as exc:
        pytest.fail(f"Redis is not reachable at {url} ({exc}); start it (.ci/run does)")
    client.flushdb()
    yield url
    client.flushdb()
    client.close()


@pytest.fixture
def redis_url() -> Iterator[str]:
    """Redis database 13 (the training tests'); the job tests override it with :data:`JOBS_REDIS_URL`."""
    yield from empty_redis(REDIS_URL)


@pytest.fixture
def production(tmp_path: Path, postgres_url: str, redis_url: str) -> Settings:
    return Settings(
        data=tmp_path / "data", database_url=postgres_url, broker_url=redis_url, api_token=TOKEN,
        environment="production",
    )


Worker = Callable[..., subprocess.Popen[bytes]]


@pytest.fixture
def start_worker(production: Settings, tmp_path: Path) -> Iterator[Worker]:
    """Start ``retamp worker`` processes on the production settings; all are stopped afterwards."""
    started: list[subprocess.Popen[bytes]] = []

    def start(concurrency: int = 1, queues: str = "jobs") -> subprocess.Popen[bytes]:
        env = {**os.environ, "RETAMP_DATA": str(production.data), "RETAMP_DATABASE_URL": production.database_url or "",
               "RETAMP_BROKER_URL": production.broker_url or ""}
        log = open(tmp_path / f"worker-{len(started)}.log", "wb")  # noqa: SIM115 (closed with the process)
        proc = subprocess.Popen(
            [sys.executable, "-m", "retamp.cli.main", "worker", "--queues", queues, "--concurrency", str(concurrency),
             "--name", f"test-{uuid.uuid4().hex[:8]}@localhost"],
            env=env, stdout=log, stderr=subprocess.STDOUT,
        )
        started.append(proc)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + 30
    for proc in started:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
