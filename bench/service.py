"""Benchmark of the service: what HTTP, the broker and the worker add to a job, and two workers' speedup.

Prints one JSON object:
- ``overhead_share``: per seed, the end-to-end time of a job through the embedded service (``retamp serve``:
  POST /jobs until GET /jobs/{id} reports done; worker warm) over the time of the same job run in this
  process by ``generate`` (warm too); the median of these ratios, minus one. Each seed runs in both arms,
  into fresh data folders. The planner works to wall-clock budgets, so under load the two arms may find
  different plans: ``same_successful_plans`` says per seed whether they stored as many. Goal < 0.05.
- ``two_worker_speedup``: one job of independent units (sampled configurations) with one worker process
  over the same job with two. Goal >= 1.8, bounded by the CPU cores this machine gives (``cpus``).
Raw times are included. ``--quick`` runs fewer repeats and a smaller speedup job; ``--broker URL`` runs
the service on another broker (e.g. redis://127.0.0.1:6379/14) instead of the embedded one.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

TOKEN = "bench-service-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
POLL_S = 0.05
OVERHEAD_JOB = {"family": "husky", "configs": 1, "drops": 1, "plans": 2, "depth": 1, "budget_s": 5.0}
SPEEDUP_JOB = {"family": "random", "robots": 1, "objects": 1, "drops": 1, "plans": 2, "depth": 1, "budget_s": 5.0}
GOALS = {"overhead_share": 0.05, "two_worker_speedup": 1.8}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def service(data: Path, workers: int, broker: str | None) -> Iterator[httpx.Client]:
    """``retamp serve`` with ``workers`` worker processes; a client for it once /healthz answers."""
    port = _free_port()
    env = {**os.environ, "RETAMP_API_TOKEN": TOKEN, "RETAMP_ENVIRONMENT": "development"}
    env.pop("RETAMP_DATABASE_URL", None)
    env.pop("RETAMP_BROKER_URL", None)
    if broker:
        env["RETAMP_BROKER_URL"] = broker
    log = open(data.parent / f"{data.name}.log", "wb")  # noqa: SIM115 (closed below)
    proc = subprocess.Popen(
        [sys.executable, "-m", "retamp.cli.main", "serve", "--port", str(port), "--data", str(data),
         "--workers", str(workers)],
        env=env, stdout=log, stderr=subprocess.STDOUT,
    )
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=60.0, headers=AUTH)
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                if client.get("/healthz").status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"retamp serve did not start; see {log.name}")
            time.sleep(0.2)
        yield client
    finally:
        client.close()
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


def through_service(client: httpx.Client, body: dict[str, Any]) -> float:
    """Seconds from POST /jobs until the job is seen done."""
    t0 = time.perf_counter()
    response = client.post("/jobs", json=body)
    response.raise_for_status()
    job_id = response.json()["id"]
    while True:
        job = client.get(f"/jobs/{job_id}").json()
        if job["state"] not in ("queued", "running"):
            break
        time.sleep(POLL_S)
    elapsed = time.perf_counter() - t0
    if job["state"] != "done":
        raise RuntimeError(f"job {job_id} ended {job['state']}: {job['error']}")
    return elapsed


def in_process(root: Path, body: dict[str, Any]) -> tuple[float, int]:
    """Seconds of ``generate`` on the same job, in this process, into a fresh data folder; plans found."""
    from retamp.settings import Settings
    from schemas.records import PlanFilter
    from services.dataset.store import open_store
    from services.pipeline.generate import GenerateParams, generate

    with open_store(Settings(data=root, database_url=None)) as store:
        t0 = time.perf_counter()
        generate(GenerateParams(**body), store)
        return time.perf_counter() - t0, store.count_plans(PlanFilter(status="success"))


def _successes(client: httpx.Client) -> int:
    return int(client.get("/stats").json()["by_status"].get("success", 0))


def overhead(tmp: Path, seeds: list[int], broker: str | None) -> dict[str, Any]:
    """Each seed in process, then through the service, one after the other (both warm), so that load from
    elsewhere falls on both arms alike."""
    warm = {**OVERHEAD_JOB, "seed": 10_000}  # the same kind of work: first calls (compilation, models) paid here
    local: list[float] = []
    served: list[float] = []
    same_plans: list[bool] = []
    with service(tmp / "served", 1, broker) as client:
        in_process(tmp / "warm-local", warm)
        through_service(client, warm)
        for seed in seeds:
            body = {**OVERHEAD_JOB, "seed": seed}
            seconds, plans = in_process(tmp / f"local-{seed}", body)
            local.append(seconds)
            before = _successes(client)
            served.append(through_service(client, body))
            same_plans.append(_successes(client) - before == plans)
    ratios = [s / t for s, t in zip(served, local, strict=True)]
    return {
        "overhead_share": round(statistics.median(ratios) - 1.0, 4),
        "overhead_share_of_sums": round(sum(served) / sum(local) - 1.0, 4),
        "overhead_job": OVERHEAD_JOB,
        "overhead_seeds": seeds,
        "in_process_s": [round(t, 3) for t in local],
        "service_s": [round(t, 3) for t in served],
        "same_successful_plans": same_plans,
    }


def speedup(tmp: Path, configs: int, broker: str | None) -> dict[str, Any]:
    body = {**SPEEDUP_JOB, "configs": configs, "seed": 7}
    warm = {**SPEEDUP_JOB, "configs": 4, "seed": 20_000}
    times = {}
    for workers in (1, 2):
        with service(tmp / f"workers-{workers}", workers, broker) as client:
            through_service(client, warm)
            times[workers] = through_service(client, body)
    return {
        "two_worker_speedup": round(times[1] / times[2], 3),
        "speedup_job": {**SPEEDUP_JOB, "configs": configs},
        "one_worker_s": round(times[1], 3),
        "two_workers_s": round(times[2], 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repeats, a smaller speedup job")
    parser.add_argument("--broker", default=None, help="broker URL of the service (default: the embedded one)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    seeds, configs = ([1, 2], 6) if args.quick else ([1, 2, 3, 4, 5], 12)
    result: dict[str, Any] = {"benchmark": "service", "quick": args.quick, "broker": args.broker or "embedded",
                              "cpus": len(os.sched_getaffinity(0))}
    with tempfile.TemporaryDirectory(prefix="retamp-bench-service-") as tmp:
        result.update(overhead(Path(tmp), seeds, args.broker))
        result.update(speedup(Path(tmp), configs, args.broker))
    result["goals"] = {
        "overhead_share < 0.05": result["overhead_share"] < GOALS["overhead_share"],
        "two_worker_speedup >= 1.8": result["two_worker_speedup"] >= GOALS["two_worker_speedup"],
    }
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
