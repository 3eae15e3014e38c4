"""Benchmark: median seconds to sample, build and check one scene of each family.

Prints one JSON object. ``--quick`` uses fewer seeds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from schemas import FAMILIES
from services.scenes.builder import build
from services.scenes.feasibility import check
from services.scenes.sampling import sample

GOAL_S = 0.5


def _median_ms(values: list[float]) -> float:
    return round(statistics.median(values), 4)


def run(seeds: int) -> dict[str, object]:
    out: dict[str, object] = {}
    for family in FAMILIES:
        t_sample, t_build, t_check, t_total = [], [], [], []
        for seed in range(seeds):
            t0 = time.perf_counter()
            scene = sample(family, seed)
            t1 = time.perf_counter()
            build(scene)
            t2 = time.perf_counter()
            report = check(scene)
            t3 = time.perf_counter()
            if not report.ok:
                raise SystemExit(f"{family} seed {seed}: sampled scene failed its check: {report.reasons}")
            t_sample.append(t1 - t0)
            t_build.append(t2 - t1)
            t_check.append(t3 - t2)
            t_total.append(t3 - t0)
        out[family] = {
            "seeds": seeds,
            "sample_median_s": _median_ms(t_sample),
            "build_median_s": _median_ms(t_build),
            "check_median_s": _median_ms(t_check),
            "total_median_s": _median_ms(t_total),
            "total_max_s": round(max(t_total), 4),
            "goal_met": statistics.median(t_total) < GOAL_S,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="5 seeds per family instead of 25")
    args = parser.parse_args()
    seeds = 5 if args.quick else 25
    sample("husky", 10_000)  # warm caches (parsed model files, compiled code) outside the timing
    families = run(seeds)
    result = {
        "benchmark": "scenes",
        "goal_total_median_s": GOAL_S,
        "families": families,
        "all_goals_met": all(f["goal_met"] for f in families.values()),  # type: ignore[index]
    }
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
