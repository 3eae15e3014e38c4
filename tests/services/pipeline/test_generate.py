"""The pipeline without servers: generate stores originals, drops and re-plans; reruns add nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from retamp.errors import InvalidInputError
from retamp.settings import get_settings
from schemas.records import PlanFilter
from services.dataset.store import open_store
from services.pipeline.generate import GenerateParams, generate, planned_units

PARAMS = GenerateParams(family="random", configs=1, drops=1, plans=2, depth=1, seed=5, budget_s=5.0, robots=1,
                        objects=1)


def test_generate_stores_originals_drops_and_replans_and_a_rerun_adds_nothing(tmp_path: Path) -> None:
    settings = get_settings(data=tmp_path)
    with open_store(settings) as store:
        summary = generate(PARAMS, store)
        assert summary.configurations >= 1 and summary.valid_plans >= 1
        plans = store.count_plans()
        originals = store.list_plans(PlanFilter(replans=False))
        replans = store.list_plans(PlanFilter(replans=True))
        assert originals
        for p in replans:
            assert p.parent_plan_id is not None and p.drop_step is not None
            if p.makespan is not None:
                assert p.full_makespan == p.drop_step + p.makespan
        again = generate(PARAMS, store)
        assert again.configurations == 0 and again.skipped == summary.configurations
        assert store.count_plans() == plans
        assert store.verify(deep=True).ok


def test_bad_parameters_are_refused_with_the_allowed_range() -> None:
    with pytest.raises(InvalidInputError, match="allowed range"):
        GenerateParams(family="random", drops=-1)
    with pytest.raises(InvalidInputError, match="known: random, husky, conveyor, shelf"):
        GenerateParams(family="kitchen")
    assert planned_units(GenerateParams(family="husky", configs=2, drops=3, depth=2)) == 2 * (1 + 3 + 9)


def test_generate_killed_at_random_moments_finishes_without_duplicates(tmp_path: Path) -> None:
    data = tmp_path / "data"
    cmd = [sys.executable, "-m", "retamp.cli.main", "generate", "--family", "random", "--configs", "2",
           "--drops", "1", "--plans", "2", "--seed", "9", "--budget-s", "4", "--robots", "1", "--objects", "1",
           "--data", str(data)]
    env = dict(os.environ)
    for delay in (6.0, 9.0, 12.0):
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
        proc.wait()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    with open_store(get_settings(data=data)) as store:
        plans = store.list_plans(limit=1000)
        assert len({p.plan_id for p in plans}) == len(plans)
        configs = {p.configuration_id for p in plans}
        assert configs
        report = store.verify(sweep_after_s=0.0, deep=True)
        assert all(problem.kind == "orphan" for problem in report.problems), report.problems
        for p in plans:
            if p.file is not None:
                assert store.read_trajectory(p.plan_id).makespan == p.makespan
