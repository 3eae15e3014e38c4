"""``retamp serve`` re-sends, while it runs, a job left without progress: here one whose row was committed
but whose start message never reached the (embedded) broker."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import httpx

from retamp.settings import Settings
from schemas.records import PlanFilter
from services.dataset.store import open_store
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units
from tests.retamp.test_serve import free_port
from tests.retamp.test_serve_resume import TOKEN, _wait


def test_serve_re_sends_a_job_without_progress_and_it_finishes_once(tmp_path: Path) -> None:
    data, log, port = tmp_path / "d", tmp_path / "serve.log", free_port()
    env = {**os.environ, "RETAMP_API_TOKEN": TOKEN, "RETAMP_REQUEUE_AFTER_S": "2", "RETAMP_RECONCILE_INTERVAL_S": "0.5"}
    env.pop("RETAMP_DATABASE_URL", None)
    env.pop("RETAMP_BROKER_URL", None)
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "retamp.cli.main", "serve", "--port", str(port), "--data", str(data)],
            env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
        )
    http = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30)
    try:
        _wait(http, lambda: http.get("/healthz").status_code == 200, 60, log)
        params = GenerateParams(family="random", configs=2, drops=0, plans=1, robots=1, objects=1, seed=4, budget_s=2.0)
        with open_store(Settings(data=data)) as store:  # after start-up, so only the reconciler can send it
            job = store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))
        final = _wait(http, lambda: (j := http.get(f"/jobs/{job.job_id}").json())["state"] == "done" and j, 120, log)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        http.close()
    assert final["done"] == final["total"] == 2, final
    assert "re-sent 1 job(s) without progress" in log.read_text()
    with open_store(Settings(data=data)) as store:
        originals = store.list_plans(PlanFilter(replans=False), limit=100)
        assert len({p.configuration_id for p in originals}) == params.configs
        report = store.verify(sweep_after_s=0.0, deep=True)
        assert all(problem.kind == "orphan" for problem in report.problems), report.problems
