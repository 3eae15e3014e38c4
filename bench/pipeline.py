"""Benchmark of the pipeline: drops and re-plans per CPU minute, and the share of time spent storing.

Prints one JSON object. On husky 2×2 scenes: ``drops_per_cpu_minute`` (execute to the dropping step,
release, settle, build and check g¹; CPU time of this process), ``replans_per_cpu_minute`` (valid re-plans
found per CPU minute by a search for 10 plans from each feasible g¹; a g¹ whose sequence space is empty
counts its CPU time and no plans), and ``storage_share`` (writing and indexing over the wall time of
``generate`` jobs with the command's defaults — 10 plans per configuration, a 10 s search budget, 2 drops,
depth 1 — one per family into one store, with each family's share beside it; each unit pays three fsyncs,
of the file, its folder and SQLite's WAL). ``--quick`` uses fewer scenes and drops.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from schemas import FAMILIES

GOALS = {"drops_per_cpu_minute": 300.0, "replans_per_cpu_minute": 30.0, "storage_share": 0.02}


def _original(seed: int) -> tuple[Any, Any] | None:
    from services.planning.plan_scene import plan_scene
    from services.scenes.sampling import sample

    scene = sample("husky", seed, robots=2, objects=2)
    best = None
    for attempt in plan_scene(scene, None, "greedy", 10.0, 3, seed):
        planned = attempt.planned
        better = best is None or (planned is not None and planned.plan.makespan < best.plan.makespan)
        if planned is not None and attempt.summary.valid and better:
            best = planned
    return None if best is None else (scene, best.trajectory)


def drops_and_replans(scenes: int, drops_per_plan: int) -> dict[str, Any]:
    from retamp.errors import InvalidInputError
    from services.planning.plan_scene import plan_scene
    from services.simulation.drops import choose_drop_steps, drops

    drop_cpu = 0.0
    n_drops = 0
    replan_cpu = 0.0
    n_replans = 0
    feasible = 0
    unplannable = 0
    for k in range(scenes):
        found = _original(2000 + k)
        if found is None:
            continue
        scene, trajectory = found
        rng = np.random.default_rng(k)
        steps = choose_drop_steps(trajectory, drops_per_plan, rng)
        c0 = time.process_time()
        results = drops(scene, trajectory, steps, rng)
        drop_cpu += time.process_time() - c0
        n_drops += len(results)
        for result in results[:2]:
            if not result.feasible:
                continue
            feasible += 1
            c1 = time.process_time()
            try:
                n_replans += sum(a.summary.valid for a in plan_scene(result.g1, None, "greedy", 10.0, 10, k))
            except InvalidInputError:
                unplannable += 1
            replan_cpu += time.process_time() - c1
    return {
        "drops": n_drops,
        "drop_cpu_s": round(drop_cpu, 3),
        "drops_per_cpu_minute": round(60.0 * n_drops / drop_cpu, 1) if drop_cpu else None,
        "feasible_g1_replanned": feasible,
        "g1_without_valid_sequences": unplannable,
        "replans": n_replans,
        "replan_cpu_s": round(replan_cpu, 3),
        "replans_per_cpu_minute": round(60.0 * n_replans / replan_cpu, 1) if replan_cpu else None,
    }


def storage(families: tuple[str, ...], configs: int) -> dict[str, Any]:
    """One generate job per family into one store; the share over all of them and per family."""
    from retamp.settings import get_settings
    from services.dataset.store import open_store
    from services.pipeline.generate import GenerateParams, generate

    per_family: dict[str, dict[str, Any]] = {}
    wall = stored = 0.0
    plans = 0
    with tempfile.TemporaryDirectory() as tmp, open_store(get_settings(data=Path(tmp))) as store:
        for family in families:
            summary = generate(GenerateParams(family=family, configs=configs, drops=2, depth=1, seed=11), store)
            wall += summary.wall_s
            stored += summary.storage_s
            plans += summary.plans
            per_family[family] = {
                "wall_s": round(summary.wall_s, 3),
                "storage_s": round(summary.storage_s, 3),
                "storage_share": round(summary.storage_s / summary.wall_s, 4) if summary.wall_s else None,
                "plans": summary.plans,
            }
    return {
        "generate_wall_s": round(wall, 3),
        "storage_s": round(stored, 3),
        "storage_share": round(stored / wall, 4) if wall else None,
        "generate_plans": plans,
        "storage_by_family": per_family,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer scenes and drops")
    args = parser.parse_args()
    t0 = time.perf_counter()
    scenes, per_plan, configs = (3, 5, 1) if args.quick else (8, 20, 2)
    families = ("husky", "conveyor") if args.quick else FAMILIES
    result: dict[str, Any] = {"benchmark": "pipeline", "quick": args.quick, "scene": "husky 2x2"}
    result.update(drops_and_replans(scenes, per_plan))
    result.update(storage(families, configs))
    result["goals"] = {
        "drops_per_cpu_minute >= 300": (result["drops_per_cpu_minute"] or 0) >= GOALS["drops_per_cpu_minute"],
        "replans_per_cpu_minute >= 30": (result["replans_per_cpu_minute"] or 0) >= GOALS["replans_per_cpu_minute"],
        "storage_share < 0.02": result["storage_share"] is not None
        and result["storage_share"] < GOALS["storage_share"],
    }
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
