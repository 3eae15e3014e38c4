"""Benchmark: batched collision checks per second (ours and MuJoCo) and accuracy on a 4-arm scene.

Prints one JSON object: per scene, the validation counts (false negatives, false-alarm rate) on random
full states, our ``check_batch`` rate (best of several repeats: the machine may be shared) and MuJoCo's
rate on the same states. ``--quick`` uses fewer states.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from services.collision.kernels import check_batch
from services.collision.validation import sample_states, validate
from services.collision.world import build_world
from services.scenes.builder import build
from services.scenes.sampling import sample

GOAL_CHECKS_PER_S = 2_000_000
GOAL_SPEEDUP = 50.0
GOAL_FALSE_ALARM_RATE = 0.05


def _best_rate(world, qs: np.ndarray, repeats: int) -> float:  # type: ignore[no-untyped-def]
    check_batch(world, qs[:2])
    best = 0.0
    for _ in range(repeats):
        t = time.perf_counter()
        check_batch(world, qs)
        best = max(best, len(qs) / (time.perf_counter() - t))
    return best


def run(states: int, repeats: int) -> dict[str, object]:
    out: dict[str, object] = {}
    for name, family, ee in (("conveyor-vacuum", "conveyor", "vacuum"), ("conveyor-gripper", "conveyor", "gripper")):
        scene = sample(family, 3, end_effector=ee)
        model = build(scene, visual=False)
        world, _ = build_world(scene, model)
        row: dict[str, object] = {
            "robots": len(scene.robots),
            "spheres_per_robot": int(world.n_sph[0]),
            "groups_per_robot": int(world.n_grp[0]),
        }
        for label, near in (("uniform", 0.0), ("near_home", 0.5)):
            rep = validate(scene, states, seed=11, model=model, world=world, near_home=near)
            qs = sample_states(scene, states, np.random.default_rng(11), near_home=near)
            ours = _best_rate(world, qs, repeats)
            row[label] = {
                **rep.as_dict(),
                "checks_per_s": round(ours),
                "mujoco_checks_per_s": round(rep.mujoco_checks_per_s),
                "speedup": round(ours / rep.mujoco_checks_per_s, 1),
            }
        out[name] = row
    out["goals"] = {
        "checks_per_s": GOAL_CHECKS_PER_S,
        "speedup": GOAL_SPEEDUP,
        "false_alarm_rate": GOAL_FALSE_ALARM_RATE,
        "false_negatives": 0,
    }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="20 000 states instead of 200 000")
    args = parser.parse_args()
    n = 20_000 if args.quick else 200_000
    print(json.dumps(run(n, 3 if args.quick else 5), indent=2))


if __name__ == "__main__":
    main()
