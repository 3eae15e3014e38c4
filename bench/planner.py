"""Benchmark of the motion planner: the collision core against MuJoCo, and planning per family.

Prints one JSON object. Collision: batched checks per second of the compiled sphere model (on every CPU
the process may use, and on one thread) and of MuJoCo (one thread) on the same random states of a 4-arm
conveyor scene (the speedup over MuJoCo compares one thread with one thread), false negatives (MuJoCo
penetration deeper than 1 mm called free) and the false-alarm rate. Planning, per family (husky 2×2,
conveyor 4×3, random 4×3, shelf 2×3), for ST-RRT* and the OMPL baseline: a greedy sequence search with a
10 s budget per scene; success = at least one plan that passed MuJoCo validation; medians of the compute
time per planned sequence (motions, MuJoCo validation and failures included) and per task (the motions of
one task that was planned, validation excluded). ``--quick`` uses fewer states and scenes (under a minute
once compiled); ``--collision-only`` runs just the collision part.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from typing import Any

FAMILIES = {"husky": (2, 2), "conveyor": (4, 3), "random": (4, 3), "shelf": (2, 3)}
BUDGET_S = 10.0


def collision(states: int) -> dict[str, Any]:
    from services.collision.validation import validate
    from services.scenes.sampling import sample

    scene = sample("conveyor", 0, robots=4, objects=3)
    validate(scene, 200, seed=1)  # compile and warm up outside the measurement
    report = validate(scene, states, seed=2)
    return {
        "scene": "conveyor 4x3 seed 0",
        "states": report.states,
        "collision_checks_per_s": round(report.threaded_checks_per_s),
        "collision_threads": report.threads,
        "collision_checks_per_s_one_thread": round(report.checks_per_s),
        "mujoco_checks_per_s": round(report.mujoco_checks_per_s),
        "speedup_vs_mujoco": round(report.checks_per_s / max(report.mujoco_checks_per_s, 1e-9), 1),
        "mujoco_colliding": report.mujoco_colliding,
        "false_negatives": report.false_negatives,
        "false_alarms": report.false_alarms,
        "false_alarm_rate": round(report.false_alarm_rate, 4),
    }


def planning(planner: str, scenes: int, budget_s: float, max_plans: int) -> dict[str, Any]:
    from retamp.errors import InvalidInputError
    from services.planning.plan_scene import plan_scene
    from services.scenes.sampling import sample

    out: dict[str, Any] = {}
    for family, (robots, objects) in FAMILIES.items():
        seq_times: list[float] = []
        task_times: list[float] = []
        first_valid_s: list[float] = []
        makespans: list[int] = []
        solved = 0
        unplannable: list[str] = []
        for seed in range(scenes):
            scene = sample(family, 1000 + seed, robots=robots, objects=objects)
            best = None
            try:
                attempts = list(plan_scene(scene, None, "greedy", budget_s, max_plans, seed, planner))
            except InvalidInputError as exc:
                unplannable.append(f"{family} seed {1000 + seed}: {exc}")
                continue
            for attempt in attempts:
                s = attempt.summary
                if s.status == "aborted":
                    continue
                seq_times.append(s.compute_s)
                task_times.extend(attempt.task_times)
                if s.valid and s.makespan is not None:
                    if best is None:
                        first_valid_s.append(s.cumulative_s)
                    best = s.makespan if best is None else min(best, s.makespan)
            if best is not None:
                solved += 1
                makespans.append(best)
        out[family] = {
            "robots": robots,
            "objects": objects,
            "scenes": scenes,
            "success_rate": round(solved / scenes, 3),
            "sequence_plan_median_s": _median(seq_times),
            "task_plan_median_s": _median(task_times),
            "first_valid_plan_median_s": _median(first_valid_s),
            "best_makespan_median": _median([float(m) for m in makespans]),
            "sequences_planned": len(seq_times),
            "unplannable": unplannable,
        }
    return out


def _collision_goals(result: dict[str, Any]) -> dict[str, bool]:
    return {
        "collision_checks_per_s >= 2e6": result["collision_checks_per_s"] >= 2e6,
        "speedup_vs_mujoco >= 50": result["speedup_vs_mujoco"] >= 50,
        "false_negatives == 0": result["false_negatives"] == 0,
        "false_alarm_rate <= 0.05": result["false_alarm_rate"] <= 0.05,
    }


def _median(values: list[float]) -> float | None:
    return round(statistics.median(values), 4) if values else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer states and scenes")
    parser.add_argument("--collision-only", action="store_true", help="only the collision core against MuJoCo")
    args = parser.parse_args()
    states, scenes, ompl_scenes = (20_000, 1, 1) if args.quick else (100_000, 10, 4)
    budget = 4.0 if args.quick else BUDGET_S
    t0 = time.perf_counter()
    result: dict[str, Any] = {"benchmark": "planner", "quick": args.quick, "search_budget_s": budget}
    result.update(collision(states))
    result["goals"] = _collision_goals(result)
    if args.collision_only:
        result["wall_s"] = round(time.perf_counter() - t0, 1)
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return
    strrt = planning("strrt", scenes, budget, max_plans=3)
    ompl = planning("ompl-rrtconnect", ompl_scenes, budget, max_plans=3)
    result["task_plan_median_s"] = _median([f["task_plan_median_s"] for f in strrt.values() if f["task_plan_median_s"]])
    result["sequence_plan_median_s"] = {k: v["sequence_plan_median_s"] for k, v in strrt.items()}
    result["success_rate"] = {k: v["success_rate"] for k, v in strrt.items()}
    result["families"] = strrt
    result["ompl_baseline"] = {
        "sequence_plan_median_s": {k: v["sequence_plan_median_s"] for k, v in ompl.items()},
        "success_rate": {k: v["success_rate"] for k, v in ompl.items()},
        "families": ompl,
    }
    result["goals"] = {
        **result["goals"],
        "task_plan_median_s <= 0.02": (result["task_plan_median_s"] or 1e9) <= 0.02,
        "conveyor 4x3 sequence median <= 0.5 s": (strrt["conveyor"]["sequence_plan_median_s"] or 1e9) <= 0.5,
        "success >= 0.95 per family": all(v["success_rate"] >= 0.95 for v in strrt.values()),
    }
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
