"""``retamp demo``: the embedded service end to end — start it, submit a small job over HTTP, follow its
progress, summarise what was stored, stop.

The demo is a list of steps (:data:`STEPS`), each a function of one :class:`Demo` that it reads and adds
to; a new step (say, train a model and ask ``/rank`` once) is one function appended to the list.
"""

from __future__ import annotations

import os
import secrets
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import httpx
import typer
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

from retamp.cli.common import DataOption, err_console, fail, print_json
from retamp.cli.progress import LoggedProgress
from retamp.cli.serve import stop

START_TIMEOUT_S = 900.0
JOB_TIMEOUT_S = 600.0
STOP_TIMEOUT_S = 60.0


@dataclass
class Demo:
    """What the steps share: the service's address and token, the job's inputs, and the summary so far."""

    url: str
    token: str
    data: Path
    seed: int
    job: dict[str, Any] = field(default_factory=lambda: {"drops": 1, "plans": 2, "depth": 1, "budget_s": 10.0})
    summary: dict[str, Any] = field(default_factory=dict)
    http: httpx.Client = field(init=False)

    def __post_init__(self) -> None:
        self.http = httpx.Client(base_url=self.url, timeout=60.0, headers={"Authorization": f"Bearer {self.token}"})

    def call(self, method: str, path: str, **kwargs: Any) -> Any:
        """One request; a 4xx/5xx answer ends the demo with the service's message."""
        response = self.http.request(method, path, **kwargs)
        if response.status_code >= 400:
            fail(f"{method} {path}: {response.status_code} {response.text[:500]}")
        return response.json()


Step = Callable[[Demo], None]


def submit_job(demo: Demo) -> None:
    """Store a husky scene sampled from the seed, then submit a drop-and-replan job on it."""
    scene = demo.call("POST", "/scenes", json={"family": "husky", "seed": demo.seed})
    job = demo.call("POST", "/jobs", json={"scene_id": scene["id"], "seed": demo.seed, **demo.job})
    demo.summary["scene"] = {k: scene[k] for k in ("id", "family", "n_robots", "n_objects")}
    demo.summary["job"] = {"id": job["id"], "total_units": job["total"]}


def follow_job(demo: Demo) -> None:
    """Poll the job until it ends, with its progress (units done of the job's total)."""
    job_id = demo.summary["job"]["id"]
    deadline = time.monotonic() + JOB_TIMEOUT_S
    columns = (TextColumn("[bold]job"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
               TimeElapsedColumn())
    with LoggedProgress(*columns, label="job", console=err_console, transient=True) as progress:
        bar = progress.add_task("queued", total=None)
        while True:
            job = demo.call("GET", f"/jobs/{job_id}")
            progress.update(bar, completed=job["done"], total=job["total"], description=job["state"])
            if job["state"] not in ("queued", "running"):
                break
            if time.monotonic() > deadline:
                fail(f"job {job_id} did not finish within {JOB_TIMEOUT_S:.0f} s (state {job['state']})")
            time.sleep(0.5)
    demo.summary["job"].update(state=job["state"], done=job["done"], error=job["error"])


def summarize(demo: Demo) -> None:
    """What the job stored: plans by status, the makespans of originals and re-plans, where the docs are."""
    plans = demo.call("GET", "/plans", params={"limit": 1000})["items"]
    originals = [p for p in plans if p["parent_plan_id"] is None]
    replans = [p for p in plans if p["parent_plan_id"] is not None]

    def makespans(rows: list[dict[str, Any]], key: str) -> list[int]:
        return sorted(r[key] for r in rows if r["status"] == "success" and r[key] is not None)

    by_status: dict[str, int] = {}
    for p in plans:
        by_status[p["status"]] = by_status.get(p["status"], 0) + 1
    demo.summary["plans"] = {
        "total": len(plans),
        "by_status": by_status,
        "original_makespans": makespans(originals, "makespan"),
        "replan_makespans": makespans(replans, "makespan"),
        "replan_full_makespans": makespans(replans, "full_makespan"),
    }
    if plans:
        demo.summary["example_trajectory"] = f"/plans/{plans[0]['plan_id']}/trajectory?format=parquet"
    demo.summary["api_docs"] = "/docs of a running service: retamp serve --data DIR, then http://127.0.0.1:8000/docs"
    demo.summary["data"] = str(demo.data)


MIN_TRAINING_PLANS = 8
MODEL_TIMEOUT_S = 600.0
EXTRA_JOB = {"family": "conveyor", "configs": 2, "drops": 1, "plans": 4, "depth": 1, "budget_s": 10.0}


def train_and_rank(demo: Demo) -> None:
    """Train a unified makespan model on the training worker (after a small conveyor job when the data holds
    fewer than MIN_TRAINING_PLANS successful plans), then rank the demo scene's sequences once with it."""
    stats = demo.call("GET", "/stats")
    if stats["by_status"].get("success", 0) < MIN_TRAINING_PLANS:
        job = demo.call("POST", "/jobs", json={**EXTRA_JOB, "seed": demo.seed})
        deadline = time.monotonic() + JOB_TIMEOUT_S
        with err_console.status("a small conveyor job for more training data"):
            while job["state"] in ("queued", "running"):
                if time.monotonic() > deadline:
                    fail(f"job {job['id']} did not finish within {JOB_TIMEOUT_S:.0f} s")
                time.sleep(0.5)
                job = demo.call("GET", f"/jobs/{job['id']}")
        demo.summary["training_job"] = {"id": job["id"], "state": job["state"], "done": job["done"]}
    known = {m["version"] for m in demo.call("GET", "/models", params={"scope": "unified"})}
    demo.call("POST", "/models/train", json={"scope": "unified", "epochs": 15})
    deadline = time.monotonic() + MODEL_TIMEOUT_S
    with err_console.status("training a unified model on the training worker"):
        while not (new := [m for m in demo.call("GET", "/models", params={"scope": "unified"})
                           if m["version"] not in known]):
            if time.monotonic() > deadline:
                fail(f"no model within {MODEL_TIMEOUT_S:.0f} s; see the worker's log in {demo.data / 'serve.log'}")
            time.sleep(1.0)
    model = new[0]
    demo.summary["model"] = {
        "version": model["version"], "plans": model["data_summary"].get("plans"),
        "test_avg_scaled_loss": model["metrics"].get("test", {}).get("avg_scaled"),
    }
    ranked = demo.call("POST", "/rank", json={"configuration": demo.summary["scene"]["id"], "scope": "unified",
                                              "candidates": 20})
    demo.summary["rank"] = {
        "model_version": ranked["model_version"], "candidates": len(ranked["ranked"]),
        "space_size": ranked["space_size"], "best": ranked["ranked"][0] if ranked["ranked"] else None,
    }


STEPS: list[tuple[str, Step]] = [
    ("submitting a job over HTTP", submit_job),
    ("following the job", follow_job),
    ("summarising the dataset", summarize),
    ("training a makespan model and ranking once", train_and_rank),
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def embedded_service(data: Path, port: int, token: str) -> Iterator[str]:
    """``retamp serve`` in a child process until the block ends; yields its URL once /healthz answers."""
    env = {**os.environ, "RETAMP_API_TOKEN": token, "RETAMP_ENVIRONMENT": "development"}
    for name in ("RETAMP_DATABASE_URL", "RETAMP_BROKER_URL"):
        env.pop(name, None)
    log_path = data / "serve.log"
    url = f"http://127.0.0.1:{port}"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "retamp.cli.main", "serve", "--port", str(port), "--data", str(data)],
            env=env, stdout=log, stderr=subprocess.STDOUT,
        )
    try:
        with err_console.status("starting the service (API and one worker process; a machine's first start compiles "
                                "the planner, a few minutes)"):
            deadline = time.monotonic() + START_TIMEOUT_S
            while not _healthy(url):
                if proc.poll() is not None or time.monotonic() > deadline:
                    fail(f"the service did not start; its log ({log_path}):\n{log_path.read_text()[-2000:]}")
                time.sleep(0.3)
        yield url
    finally:
        with err_console.status("stopping the service"):
            stop(proc, STOP_TIMEOUT_S)


def _healthy(url: str) -> bool:
    try:
        return httpx.get(f"{url}/healthz", timeout=2.0).status_code == 200
    except httpx.HTTPError:
        return False


def demo(
    seed: Annotated[int, typer.Option(min=0, help="seed of the scene and of the job")] = 0,
    port: Annotated[int | None, typer.Option(min=1, max=65535, help="port (default: a free one)")] = None,
    data: DataOption = None,
) -> None:
    """Start the embedded service, submit a small drop-and-replan job over HTTP, follow it, summarise, stop.

    Without --data the service runs in a temporary folder that is removed afterwards.
    """
    token = os.environ.get("RETAMP_API_TOKEN") or secrets.token_urlsafe(24)
    with tempfile.TemporaryDirectory(prefix="retamp-demo-") as tmp:
        root = Path(data) if data is not None else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        with embedded_service(root, port or free_port(), token) as url:
            run = Demo(url=url, token=token, data=root, seed=seed)
            err_console.print(f"service at {url} (API docs at {url}/docs), data in {root}")
            for title, step in STEPS:
                err_console.print(f"[bold]»[/bold] {title}")
                step(run)
            run.http.close()
        run.summary["wall_s"] = round(time.perf_counter() - started, 1)
        if data is None:
            run.summary["data"] = "(temporary folder, removed; pass --data DIR to keep it)"
        print_json({"demo": run.summary})
    if run.summary["job"]["state"] != "done":
        raise typer.Exit(1)
