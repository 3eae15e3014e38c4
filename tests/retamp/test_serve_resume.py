"""A ``retamp serve`` killed with SIGKILL mid-job (API and worker at once) resumes the job when it starts
again, and finishes it with every unit counted once and nothing indexed that is not on disk."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

from retamp.settings import Settings
from schemas.records import PlanFilter
from services.dataset.store import open_store
from tests.retamp.test_serve import free_port

TOKEN = "resume-test-token"
JOB = {"family": "random", "robots": 1, "objects": 1, "configs": 6, "drops": 1, "plans": 1, "depth": 1, "seed": 3,
       "budget_s": 2.0}


def _serve(data: Path, port: int, log: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "RETAMP_API_TOKEN": TOKEN}
    env.pop("RETAMP_DATABASE_URL", None)
    env.pop("RETAMP_BROKER_URL", None)
    with open(log, "ab") as out:
        return subprocess.Popen(
            [sys.executable, "-m", "retamp.cli.main", "serve", "--port", str(port), "--data", str(data)],
            env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
        )


def _wait(http: httpx.Client, predicate: Any, timeout_s: float, log: Path) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            value = predicate()
            if value:
                return value
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    raise AssertionError(log.read_text()[-3000:])


def test_a_killed_service_resumes_its_job_and_finishes_it_once(tmp_path: Path) -> None:
    data, log, port = tmp_path / "d", tmp_path / "serve.log", free_port()
    http = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30, headers={"Authorization": f"Bearer {TOKEN}"})
    proc = _serve(data, port, log)
    try:
        _wait(http, lambda: http.get("/healthz").status_code == 200, 60, log)
        job = http.post("/jobs", json=JOB).json()
        running = _wait(http, lambda: (j := http.get(f"/jobs/{job['id']}").json())["done"] >= 2 and j, 120, log)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the API and its worker, at once
        proc.wait()
    assert running["state"] == "running" and running["done"] < running["total"] == 12, running

    proc = _serve(data, port, log)
    try:
        _wait(http, lambda: http.get("/healthz").status_code == 200, 60, log)
        final = _wait(http, lambda: (j := http.get(f"/jobs/{job['id']}").json())["state"] != "running" and j, 180, log)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        http.close()
    assert final["state"] == "done" and final["done"] == final["total"] == 12, final
    assert "resuming 1 unfinished job" in log.read_text()
    with open_store(Settings(data=data)) as store:
        originals = store.list_plans(PlanFilter(replans=False), limit=1000)
        assert len({p.configuration_id for p in originals}) == JOB["configs"]
        report = store.verify(sweep_after_s=0.0, deep=True)
        assert all(problem.kind == "orphan" for problem in report.problems), report.problems
