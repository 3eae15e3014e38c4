"""Benchmark of the service: what HTTP, the broker and the worker add to a job, and two workers' speedup.

Prints one JSON object:
- ``overhead_share``: per seed, the end-to-end time of a job through the embedded service (``retamp serve``
  with one worker: POST /jobs until GET /jobs/{id} reports done) over the time of the same job run in this
  process by ``generate``; the median of these ratios, minus one. Goal < 0.05. The two arms run one after
  the other for each seed, in alternating order, so that load from elsewhere falls on both alike. The
  planner's budgets are iterations and the searches end within their wall-clock budget, so both arms do the
  same work: ``same_successful_plans`` says per seed whether they stored as many plans.
- ``two_worker_speedup``: the time of one job of independent configurations on a service with one worker
  over the same job on a service with two; the median over repeats (each repeat a new seed, run on both
  services in alternating order). Goal >= 1.8, bounded by the CPU cores this machine gives (``cpus``) and
  by what else runs on them: ``load_average`` is the machine's 1-minute load before each timed run.

Both arms are warm before anything is timed: the services' workers and this process have planned, dropped
and stored a job of the same kind (imports, compiled kernels, models), with a root configuration for
every worker process. Every timed value is listed. ``--quick`` runs smaller jobs and fewer repeats;
``--broker URL`` runs the services on another broker (e.g. redis://127.0.0.1:6379/14, two services at once:
databases URL and URL + 1) instead of the embedded one.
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
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

TOKEN = "bench-service-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
POLL_S = 0.02
"""Interval of GET /jobs/{id} while an overhead job runs: it adds up to this much to the job's time."""
SPEEDUP_POLL_S = 0.25
"""The same for the speedup jobs (tens of seconds), where each poll would take CPU from the workers."""
UNIT = {"family": "husky", "plans": 2, "depth": 1, "budget_s": 30.0}
"""A search budget that the searches end well within (by their plan count or by trying every sequence), so
that with the planner's iteration budgets both arms do the same work."""


@dataclass(frozen=True)
class Plan:
    overhead_job: dict[str, Any]
    seeds: list[int]
    speedup_job: dict[str, Any]
    repeats: int


SPEEDUP_UNIT = {**UNIT, "budget_s": 5.0}
"""Searches cut at 5 s: no one configuration's unit outlasts the others by much (the job ends with its last)."""
FULL = Plan({**UNIT, "configs": 3, "drops": 2}, [1, 2, 3], {**SPEEDUP_UNIT, "configs": 16, "drops": 1}, 3)
QUICK = Plan({**UNIT, "configs": 1, "drops": 2}, [1, 2], {**SPEEDUP_UNIT, "configs": 4, "drops": 1}, 1)
WARM_SEED = 10_000
SPEEDUP_SEED = 20_000
GOALS = {"overhead_share": 0.05, "two_worker_speedup": 1.8}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def load_1m() -> float:
    return round(os.getloadavg()[0], 2)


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


def through_service(client: httpx.Client, body: dict[str, Any], poll_s: float = POLL_S) -> float:
    """Seconds from POST /jobs until the job is seen done."""
    t0 = time.perf_counter()
    response = client.post("/jobs", json=body)
    response.raise_for_status()
    job_id = response.json()["id"]
    while True:
        job = client.get(f"/jobs/{job_id}").json()
        if job["state"] not in ("queued", "running"):
            break
        time.sleep(poll_s)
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


def warm(client: httpx.Client, job: dict[str, Any], workers: int, seed: int) -> float:
    """One untimed job of the benchmark's kind, with root configurations for each worker process."""
    return through_service(client, {**job, "configs": 2 * workers, "seed": seed})


def overhead(client: httpx.Client, tmp: Path, job: dict[str, Any], seeds: list[int]) -> dict[str, Any]:
    in_process(tmp / "warm-local", {**job, "configs": 2, "seed": WARM_SEED})
    local: list[float] = []
    served: list[float] = []
    same_plans: list[bool] = []
    load: list[float] = []
    for i, seed in enumerate(seeds):
        body = {**job, "seed": seed}
        load.append(load_1m())
        before = _successes(client)
        if i % 2 == 0:
            seconds, plans = in_process(tmp / f"local-{seed}", body)
            served.append(through_service(client, body))
        else:
            served.append(through_service(client, body))
            seconds, plans = in_process(tmp / f"local-{seed}", body)
        local.append(seconds)
        same_plans.append(_successes(client) - before == plans)
    ratios = [s / t for s, t in zip(served, local, strict=True)]
    return {
        "overhead_share": round(statistics.median(ratios) - 1.0, 4),
        "overhead_share_of_sums": round(sum(served) / sum(local) - 1.0, 4),
        "overhead_shares": [round(r - 1.0, 4) for r in ratios],
        "overhead_job": job,
        "overhead_seeds": seeds,
        "in_process_s": [round(t, 3) for t in local],
        "service_s": [round(t, 3) for t in served],
        "same_successful_plans": same_plans,
        "overhead_load_average": load,
    }


def speedup(one: httpx.Client, two: httpx.Client, job: dict[str, Any], repeats: int) -> dict[str, Any]:
    times: dict[int, list[float]] = {1: [], 2: []}
    load: list[float] = []
    for r in range(repeats):
        body = {**job, "seed": SPEEDUP_SEED + r}
        load.append(load_1m())
        order = [(1, one), (2, two)] if r % 2 == 0 else [(2, two), (1, one)]
        for workers, client in order:
            times[workers].append(through_service(client, body, SPEEDUP_POLL_S))
    ratios = [a / b for a, b in zip(times[1], times[2], strict=True)]
    return {
        "two_worker_speedup": round(statistics.median(ratios), 3),
        "two_worker_speedups": [round(r, 3) for r in ratios],
        "speedup_job": job,
        "one_worker_s": [round(t, 3) for t in times[1]],
        "two_workers_s": [round(t, 3) for t in times[2]],
        "speedup_load_average": load,
    }


def _second_broker(broker: str | None) -> str | None:
    """The broker of the two-worker service: the embedded one of its own data folder, or the next database."""
    if broker is None:
        return None
    base, _, db = broker.rpartition("/")
    return f"{base}/{int(db) + 1}" if db.isdigit() else broker


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="smaller jobs, fewer repeats")
    parser.add_argument("--broker", default=None, help="broker URL of the service (default: the embedded one)")
    args = parser.parse_args()
    plan = QUICK if args.quick else FULL
    t0 = time.perf_counter()
    result: dict[str, Any] = {"benchmark": "service", "quick": args.quick, "broker": args.broker or "embedded",
                              "cpus": len(os.sched_getaffinity(0)), "load_average_start": load_1m()}
    with tempfile.TemporaryDirectory(prefix="retamp-bench-service-") as name, ExitStack() as stack:
        tmp = Path(name)
        one = stack.enter_context(service(tmp / "one-worker", 1, args.broker))
        warm(one, plan.overhead_job, 1, WARM_SEED)
        warm(one, plan.speedup_job, 1, WARM_SEED + 1)
        result.update(overhead(one, tmp, plan.overhead_job, plan.seeds))
        two = stack.enter_context(service(tmp / "two-workers", 2, _second_broker(args.broker)))
        warm(two, plan.speedup_job, 2, WARM_SEED + 2)
        result.update(speedup(one, two, plan.speedup_job, plan.repeats))
    result["load_average_end"] = load_1m()
    result["goals"] = {
        "overhead_share < 0.05": result["overhead_share"] < GOALS["overhead_share"],
        "two_worker_speedup >= 1.8": result["two_worker_speedup"] >= GOALS["two_worker_speedup"],
    }
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
