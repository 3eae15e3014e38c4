"""Stored records: ids are hashes of their inputs; records refuse inconsistent rows."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone

import pytest
from pydantic import ValidationError

from schemas import Sequence, Task
from schemas.records import (
    ConfigurationRecord,
    FileRecord,
    JobRecord,
    PlanRecord,
    canonical_json,
    job_id_for,
    plan_id_for,
    sequence_json,
)
from tests.conftest import one_arm_scene

SEQ = Sequence(tasks=(Task(type="pick", robots=("r0",), object="b0"),))


def _config(**kw: object) -> ConfigurationRecord:
    return ConfigurationRecord.from_scene(one_arm_scene(), **kw)  # type: ignore[arg-type]


def _plan(**kw: object) -> PlanRecord:
    fields: dict[str, object] = {"seed": 0, "code_version": "v1", "status": "success", "planning_time_s": 1.0}
    fields.update(kw)
    fields.setdefault("makespan", 10)
    return PlanRecord.for_sequence(_config(), SEQ, **fields)  # type: ignore[arg-type]


def test_configuration_id_is_the_scene_content_hash() -> None:
    cfg = _config()
    scene = one_arm_scene()
    assert cfg.configuration_id == scene.content_hash()
    assert ConfigurationRecord.from_scene(one_arm_scene(seed=5)).configuration_id == cfg.configuration_id
    assert cfg.scene_config() == scene
    assert (cfg.family, cfg.n_robots, cfg.n_objects, cfg.feasible) == ("random", 1, 1, True)


def test_plan_id_hashes_configuration_sequence_seed_and_code_version() -> None:
    base = plan_id_for("a" * 64, SEQ, 0, "v1")
    assert base == plan_id_for("a" * 64, Sequence.model_validate_json(sequence_json(SEQ)), 0, "v1")
    assert len(base) == 64 and int(base, 16) >= 0
    other = Sequence(tasks=(Task(type="pick", robots=("r1",), object="b0"),))
    variants = {
        plan_id_for("b" * 64, SEQ, 0, "v1"),
        plan_id_for("a" * 64, other, 0, "v1"),
        plan_id_for("a" * 64, SEQ, 1, "v1"),
        plan_id_for("a" * 64, SEQ, 0, "v2"),
    }
    assert base not in variants and len(variants) == 4
    assert _plan().plan_id == plan_id_for(_config().configuration_id, SEQ, 0, "v1")


def test_canonical_json_ignores_key_order() -> None:
    assert canonical_json({"b": 1, "a": [1, 2]}) == '{"a":[1,2],"b":1}'
    assert job_id_for("generate", {"a": 1, "b": 2}) == job_id_for("generate", {"b": 2, "a": 1})
    assert job_id_for("generate", {"a": 1}) != job_id_for("train", {"a": 1})


def test_a_replan_takes_parent_and_drop_step_from_its_configuration() -> None:
    g1 = ConfigurationRecord.from_scene(one_arm_scene(), parent_plan_id="c" * 64, drop_step=7)
    plan = PlanRecord.for_sequence(
        g1, SEQ, seed=0, code_version="v1", status="success", planning_time_s=0.5, makespan=9
    )
    assert (plan.parent_plan_id, plan.drop_step, plan.full_makespan) == ("c" * 64, 7, 16)
    assert _plan().full_makespan == 10


def test_inconsistent_records_are_refused() -> None:
    with pytest.raises(ValidationError, match="parent_plan_id and drop_step go together"):
        _config(parent_plan_id="c" * 64)
    with pytest.raises(ValidationError, match="needs a makespan"):
        _plan(makespan=None)
    with pytest.raises(ValidationError, match="file, row_group and sha256 go together"):
        _plan().model_validate({**_plan().model_dump(), "file": "trajectories/x.parquet"})
    with pytest.raises(ValidationError, match="not a JSON document"):
        PlanRecord.model_validate({**_plan().model_dump(), "sequence": "{tasks"})
    with pytest.raises(ValidationError, match="'success', 'failed', 'aborted' or 'infeasible'"):
        PlanRecord.model_validate({**_plan().model_dump(), "status": "lost"})
    with pytest.raises(ValidationError, match="at least 64"):
        FileRecord(file="trajectories/x.parquet", sha256="abc", bytes=1, rows=1)
    with pytest.raises(ValidationError, match="infeasible_reason"):
        ConfigurationRecord.model_validate({**_config().model_dump(), "feasible": False})
    assert not _config(infeasible_reason="dropped object out of reach").feasible


def test_timestamps_are_utc() -> None:
    naive = datetime(2026, 1, 1, 12, 0)
    job = JobRecord(job_id="j", kind="k", created=naive, updated=naive)
    assert job.created.tzinfo is UTC and job.created.hour == 12
    cet = datetime(2026, 1, 1, 13, 0, tzinfo=timezone(timedelta(hours=1)))
    assert JobRecord(job_id="j", kind="k", created=cet).created == datetime(2026, 1, 1, 12, 0, tzinfo=UTC)
