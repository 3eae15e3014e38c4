"""``retamp serve``: the embedded service (API and a real worker process, SQLite and the embedded broker)
runs a job submitted over HTTP and stops both processes cleanly on SIGTERM."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from retamp.settings import DEVELOPMENT_TOKEN

TOKEN = "serve-test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.skipif(sys.platform != "linux", reason="reads child processes from /proc")
def test_serve_runs_a_job_over_http_and_stops_api_and_worker_on_sigterm(tmp_path: Path) -> None:
    port = free_port()
    env = {**os.environ, "RETAMP_API_TOKEN": TOKEN}
    for name in ("RETAMP_DATABASE_URL", "RETAMP_BROKER_URL"):
        env.pop(name, None)
    log = tmp_path / "serve.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "retamp.cli.main", "serve", "--port", str(port), "--data", str(tmp_path / "d")],
            env=env, stdout=out, stderr=subprocess.STDOUT,
        )
    url = f"http://127.0.0.1:{port}"
    try:
        with httpx.Client(base_url=url, timeout=30) as http:
            deadline = time.monotonic() + 60
            while True:
                try:
                    if http.get("/healthz").status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                assert time.monotonic() < deadline and proc.poll() is None, log.read_text()[-2000:]
                time.sleep(0.3)
            assert http.get("/readyz").json()["broker"] == "ok"
            scene = http.post("/scenes", json={"family": "random", "seed": 1, "robots": 1, "objects": 1}, headers=AUTH)
            body = {"scene_id": scene.json()["id"], "drops": 1, "plans": 1, "depth": 1, "seed": 1, "budget_s": 2.0}
            job = http.post("/jobs", json=body, headers=AUTH).json()
            deadline = time.monotonic() + 120
            while (state := http.get(f"/jobs/{job['id']}").json())["state"] in ("queued", "running"):
                assert time.monotonic() < deadline, (state, log.read_text()[-2000:])
                time.sleep(0.3)
            assert state["state"] == "done" and state["done"] == state["total"], state
            assert http.get("/plans").json()["total"] >= 1
        workers = children(proc.pid)
        assert workers, "no worker process"
    finally:
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=60)
    assert rc == 0, log.read_text()[-2000:]
    assert not [pid for pid in workers if alive(pid)]
    assert "Traceback" not in log.read_text()


def test_serve_refuses_the_default_token_outside_development(tmp_path: Path) -> None:
    env = {**os.environ, "RETAMP_ENVIRONMENT": "production", "RETAMP_API_TOKEN": DEVELOPMENT_TOKEN}
    done = subprocess.run(
        [sys.executable, "-m", "retamp.cli.main", "serve", "--port", str(free_port()), "--data", str(tmp_path)],
        env=env, capture_output=True, text=True, timeout=60,
    )
    assert done.returncode == 1
    assert "RETAMP_API_TOKEN" in done.stderr and "Traceback" not in done.stderr
