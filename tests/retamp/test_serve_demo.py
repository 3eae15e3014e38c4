"""``retamp demo``: starts the embedded service, runs a small job over HTTP, prints the summary, stops."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path


def test_the_demo_runs_a_job_on_the_embedded_service_and_leaves_nothing_running(tmp_path: Path) -> None:
    data = tmp_path / "demo"
    done = subprocess.run(
        [sys.executable, "-m", "retamp.cli.main", "demo", "--data", str(data)],
        env={**os.environ, "RETAMP_API_TOKEN": "demo-test-token"}, capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads(done.stdout)["demo"]
    assert summary["job"]["state"] == "done" and summary["job"]["done"] == summary["job"]["total_units"]
    assert summary["scene"]["family"] == "husky"
    assert summary["plans"]["total"] >= 1 and "/docs" in summary["api_docs"]
    assert (data / "index.sqlite").is_file() and (data / "broker.sqlite").is_file()
    assert "stopped" in (data / "serve.log").read_text()
