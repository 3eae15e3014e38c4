"""Benchmark: the collision core against MuJoCo per scene family and tool, and its batched rate.

For every family and end effector, one sampled scene (seed ``--seed``) and ``--states`` random full
states of it in two modes (uniform joints; half of them near the home pose, where most states are
free): false negatives (MuJoCo penetration deeper than 1 mm called free: must be 0), the false-alarm
rate, and ``check_batch``'s rate (median and best of ``--repeats`` timings: the machine may be shared)
beside MuJoCo's. Prints one JSON object; ``--quick`` uses 20 000 states.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import cast

import numpy as np

from services.collision.kernels import check_batch
from services.collision.validation import sample_states, validate
from services.collision.world import World, build_world
from services.scenes.builder import build
from services.scenes.sampling import sample

FAMILIES = ("random", "husky", "conveyor", "shelf")
TOOLS = ("vacuum", "gripper")
MODES = {"uniform": 0.0, "near_home": 0.5}
GOAL_FALSE_ALARM_RATE = 0.05


def _rates(world: World, qs: np.ndarray, repeats: int) -> tuple[float, float]:
    check_batch(world, qs[:2])
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        check_batch(world, qs)
        rates.append(len(qs) / (time.perf_counter() - t))
    return statistics.median(rates), max(rates)


def probe(family: str, tool: str, seed: int, states: int, repeats: int) -> dict[str, object]:
    scene = sample(family, seed, end_effector=tool)
    model = build(scene, visual=False)
    world, _ = build_world(scene, model)
    row: dict[str, object] = {"robots": len(scene.robots), "spheres_per_robot": int(world.n_sph[0])}
    for label, near in MODES.items():
        rep = validate(scene, states, seed=11, model=model, world=world, near_home=near)
        median, best = _rates(world, sample_states(scene, states, np.random.default_rng(11), near_home=near), repeats)
        row[label] = {
            "false_negatives": rep.false_negatives,
            "false_alarms": rep.false_alarms,
            "mujoco_free": rep.states - rep.mujoco_colliding,
            "false_alarm_rate": round(rep.false_alarm_rate, 4),
            "worst_missed_penetration_mm": round(1000 * rep.worst_missed_penetration, 2),
            "checks_per_s_median": round(median),
            "checks_per_s_best": round(best),
            "mujoco_checks_per_s": round(rep.mujoco_checks_per_s),
        }
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="20 000 states instead of 100 000")
    parser.add_argument("--states", type=int, help="states per scene and mode (overrides --quick)")
    parser.add_argument("--family", choices=FAMILIES, action="append", help="default: every family")
    parser.add_argument("--tool", choices=TOOLS, action="append", help="default: both")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    states = args.states or (20_000 if args.quick else 100_000)
    t0 = time.perf_counter()
    out: dict[str, object] = {"benchmark": "collision_probe", "states": states, "seed": args.seed}
    rows: dict[str, dict[str, object]] = {
        f"{family}-{tool}": probe(family, tool, args.seed, states, args.repeats)
        for family in args.family or FAMILIES
        for tool in args.tool or TOOLS
    }
    out["scenes"] = rows
    missed = 0
    for row in rows.values():
        for mode in MODES:
            missed += cast(dict[str, int], row[mode])["false_negatives"]
    out["false_negatives"] = missed
    out["goals"] = {"false_negatives": 0, "false_alarm_rate": GOAL_FALSE_ALARM_RATE}
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
