"""Benchmark of ``/rank``: latency of ranking 100 sequences of one configuration, in process and over HTTP.

Prints one JSON object: ``rank100_p50_ms`` / ``rank100_p99_ms`` (``Ranker.rank`` with 100 given sequences:
checks, features, one forward pass, sort), ``http_rank100_p50_ms`` (the same request as ``POST /rank``
against the app served by uvicorn on a free local port, from a client of the standard library on one
kept-alive connection sending a body encoded once: the latency of the service, reading the whole answer),
``http_httpx_rank100_p50_ms`` (the same with httpx encoding the body on every request: what a Python
client script sees; the two clients alternate request by request), and, as baselines measured in
the same process, ``encode100_p50_ms`` (features alone), ``forward100_p50_ms`` (the network alone, its
frozen graph as ranking runs it) and ``forward100_eager_p50_ms`` (the same network as trained, eager).
``joint_replay100_ms`` is what a model trained with ``--joint-replay`` adds to ranking 100 sequences of a
configuration it has not seen: the median, over sampled conveyor configurations, of timing 100 of each one's
feasible candidates with a fresh :class:`~services.learning.joint_replay.JointReplay` (its candidate
generation included); ``waiting_replay100_ms`` the same for the waiting replay, what ``--waiting-replay``
adds on top.

The model is the active ``conveyor`` model of ``--data``. When there is none (a clean data folder), the
benchmark first generates a tiny dataset with the real pipeline (planner, drops, store) and trains a
model of the full architecture on it for a few epochs, and says so under ``setup``. The 100 sequences
are drawn from the sequence space of a 4-robot, 3-object conveyor scene in which every robot counts as
reaching every object (ranking cost does not depend on feasibility).
"""

from __future__ import annotations

import argparse
import json
import socket
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

GOALS = {"rank100_p50_ms": 5.0, "rank100_p99_ms": 10.0, "http_rank100_p50_ms": 15.0}
SCOPE = "conveyor"


def _ensure_model(data: Path, quick: bool) -> dict[str, Any]:
    from retamp.settings import Settings
    from schemas.records import PlanFilter
    from services.dataset.store import DatasetStore
    from services.learning import registry
    from services.learning.errors import NoActiveModelError
    from services.learning.trainer import train_and_register
    from services.learning.training import TrainParams
    from services.pipeline.generate import generate
    from services.pipeline.params import GenerateParams

    with DatasetStore(Settings(data=data)) as store:
        try:
            record = registry.active(store, SCOPE)
            return {"model": record.version, "trained_here": False}
        except NoActiveModelError:
            pass
        t0 = time.perf_counter()
        valid = 0
        for configs in (3, 6, 12):
            params = GenerateParams(family=SCOPE, configs=configs, drops=0 if quick else 1, plans=6, depth=1,
                                    seed=0, budget_s=3.0)
            valid = generate(params, store).valid_plans
            with_plans = {p.configuration_id for p in store.list_plans(PlanFilter(status="success"), limit=1000)}
            if len(with_plans) >= 2:
                break
        t1 = time.perf_counter()
        outcome = train_and_register(store, TrainParams(scope=SCOPE, epochs=3 if quick else 10))
        return {
            "model": outcome.record.version,
            "trained_here": True,
            "note": "no active model in the data folder: generated a tiny dataset with the real pipeline and "
            "trained the full architecture on it for a few epochs (its predictions are not meaningful)",
            "generated_valid_plans": valid,
            "generate_s": round(t1 - t0, 1),
            "train_s": round(time.perf_counter() - t1, 1),
        }


def _scene_and_sequences() -> tuple[Any, list[Any]]:
    from services.learning.candidates import sample_candidates
    from services.planning.sequences import Reach, SequenceSpace
    from services.scenes.sampling import sample

    scene = sample(SCOPE, 7, objects=3)
    everyone = frozenset(r.id for r in scene.robots)
    space = SequenceSpace(scene, {o.id: Reach(everyone, everyone) for o in scene.objects})
    return scene, sample_candidates(space, 100, seed=0)


def _timed_once(fn: Any) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1000.0


def _timed(fn: Any, n: int) -> np.ndarray:
    for _ in range(5):
        fn()
    return np.array([_timed_once(fn) for _ in range(n)])


def _joint_replay_ms(configurations: int, waits: bool = False) -> float:
    from services.learning.candidates import sample_candidates
    from services.learning.joint_replay import JointReplay
    from services.scenes.sampling import sample

    times = []
    for seed in range(configurations):
        scene = sample(SCOPE, 100 + seed, objects=3)
        t0 = time.perf_counter()
        replay = JointReplay(scene, waits)
        space = replay.planner.sequence_space()
        for sequence in sample_candidates(space, 100, seed=0):
            replay.makespan(sequence)
        times.append((time.perf_counter() - t0) * 1000.0)
    return float(np.median(times))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _http(data: Path, body: dict[str, Any], n: int) -> tuple[np.ndarray, np.ndarray]:
    import http.client

    import httpx
    import uvicorn

    from api.app import create_app
    from retamp.settings import Settings

    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(Settings(data=data)), host="127.0.0.1", port=port,
                                           log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if time.monotonic() > deadline:
            raise RuntimeError("uvicorn did not start within 30 s")
        time.sleep(0.05)
    encoded = json.dumps(body).encode()
    headers = {"content-type": "application/json"}
    lean = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as client:

            def post_lean() -> None:
                lean.request("POST", "/rank", encoded, headers)
                res = lean.getresponse()
                answer = res.read()
                if res.status != 200:
                    raise RuntimeError(f"POST /rank answered {res.status}: {answer.decode()}")

            def post_httpx() -> None:
                res = client.post("/rank", json=body)
                if res.status_code != 200:
                    raise RuntimeError(f"POST /rank answered {res.status_code}: {res.text}")

            for _ in range(5):
                post_lean()
                post_httpx()
            lean_ms, httpx_ms = np.empty(n), np.empty(n)
            for i in range(n):
                lean_ms[i] = _timed_once(post_lean)
                httpx_ms[i] = _timed_once(post_httpx)
            return lean_ms, httpx_ms
    finally:
        lean.close()
        server.should_exit = True
        thread.join(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repetitions; a tiny model when none exists")
    parser.add_argument("--data", type=Path, default=None, help="data folder (default: a fresh temporary one)")
    args = parser.parse_args()
    import torch

    from retamp.settings import Settings
    from services.dataset.store import DatasetStore
    from services.learning import registry
    from services.learning.features import encode
    from services.learning.ranking import Ranker

    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        data = args.data or Path(tmp) / "data"
        setup = _ensure_model(data, args.quick)
        scene, sequences = _scene_and_sequences()
        n = 100 if args.quick else 500
        with DatasetStore(Settings(data=data)) as store:
            ranker = Ranker(store)
            record = registry.active(store, SCOPE)
            frozen = ranker.frozen(record)
            rank_ms = _timed(lambda: ranker.rank(scene, sequences), n)
            encode_ms = _timed(lambda: encode(scene, sequences, False), n)
            f = encode(scene, sequences, False)
            x, pad = torch.from_numpy(f.x), torch.from_numpy(f.padding)

            def forward(net: Any) -> None:
                with torch.inference_mode():
                    net(x, pad)

            forward_ms = _timed(lambda: forward(frozen), n)
            eager_ms = _timed(lambda: forward(frozen.net), n)
        body = {"configuration": scene.model_dump(mode="json"),
                "sequences": [s.model_dump(mode="json") for s in sequences], "scope": SCOPE}
        http_ms, httpx_ms = _http(data, body, n // 2)
    joint_ms = _joint_replay_ms(1 if args.quick else 3)
    waiting_ms = _joint_replay_ms(1 if args.quick else 3, waits=True)
    out: dict[str, Any] = {
        "rank100_p50_ms": round(float(np.percentile(rank_ms, 50)), 3),
        "rank100_p99_ms": round(float(np.percentile(rank_ms, 99)), 3),
        "http_rank100_p50_ms": round(float(np.percentile(http_ms, 50)), 3),
        "http_rank100_p99_ms": round(float(np.percentile(http_ms, 99)), 3),
        "http_httpx_rank100_p50_ms": round(float(np.percentile(httpx_ms, 50)), 3),
        "encode100_p50_ms": round(float(np.percentile(encode_ms, 50)), 3),
        "forward100_p50_ms": round(float(np.percentile(forward_ms, 50)), 3),
        "forward100_eager_p50_ms": round(float(np.percentile(eager_ms, 50)), 3),
        "joint_replay100_ms": round(joint_ms, 1),
        "waiting_replay100_ms": round(waiting_ms, 1),
        "http_over_in_process": round(float(np.median(http_ms) / np.median(rank_ms)), 2),
        "repetitions": n,
        "sequences": len(sequences),
        "torch_threads": torch.get_num_threads(),
        "goals": GOALS,
        "met": {},
        "setup": setup,
        "wall_s": 0.0,
    }
    out["met"] = {k: out[k] <= v for k, v in GOALS.items()}
    out["wall_s"] = round(time.perf_counter() - started, 1)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
