"""The dataset store: the one surface the pipeline, the workers, the API and the CLI call.

Trajectories go to Parquet files (one closed file per unit of work), everything else to the SQL index;
a file is durable on disk before the transaction that indexes it and its plans commits, so the index
never names a file that is not there. Every insert ignores rows already stored: a unit of work may run
any number of times.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

from sqlalchemy.exc import IntegrityError

from retamp.settings import Settings, get_settings
from schemas.plan import Plan
from schemas.records import (
    ConfigurationRecord,
    DatasetStats,
    FileRecord,
    JobRecord,
    PlanFilter,
    PlanRecord,
    VerifyReport,
)
from schemas.trajectory import Trajectory
from services.dataset import export, jobs, queries
from services.dataset.arrow import trajectory_sha256
from services.dataset.db import database_url
from services.dataset.errors import CorruptDataError, DatasetError, NotFoundError, StoreInputError
from services.dataset.index import SqlIndex
from services.dataset.layout import open_layout, resolve, unit_file
from services.dataset.parquet_reader import TrajectoryFile
from services.dataset.parquet_writer import FilePlan, WrittenPlan, write_file
from services.dataset.verify import SWEEP_AFTER_S, verify


class PlanEntry(NamedTuple):
    """A plan to store: its record, its trajectory (None for failed attempts) and its timed actions."""

    record: PlanRecord
    trajectory: Trajectory | None = None
    plan: Plan | None = None


UnitPlans = Sequence[PlanEntry | tuple[PlanRecord, Trajectory | None]]


class DatasetStore:
    """Parquet files under ``settings.data`` and the SQL index at ``settings.database_url``."""

    def __init__(self, settings: Settings | None = None) -> None:
        self.settings = settings or get_settings()
        self.root = Path(self.settings.data).resolve()
        self.url = database_url(self.settings)
        self._index: SqlIndex | None = None

    # --- lifecycle ---

    def open(self) -> DatasetStore:
        """Check the data folder's layout version and bring the index to the head migration."""
        if self._index is None:
            open_layout(self.root)
            index = SqlIndex.from_url(self.url)
            try:
                index.upgrade()
            except BaseException:
                index.dispose()
                raise
            self._index = index
        return self

    def close(self) -> None:
        if self._index is not None:
            self._index.dispose()
            self._index = None

    def __enter__(self) -> DatasetStore:
        return self.open()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    @property
    def index(self) -> SqlIndex:
        if self._index is None:
            raise DatasetError("the dataset store is not open; call open() first")
        return self._index

    # --- writes ---

    def write_unit(self, configs: Sequence[ConfigurationRecord], plans: UnitPlans) -> FileRecord | None:
        """Store one unit of work: its configurations, its plans and one file with their trajectories.

        Plans already in the index are skipped (their first stored version stays); the file is named by
        the remaining plans, so a rerun writes the same file. Returns the new file's record, or None when
        no new plan has a trajectory.
        """
        entries = [e if isinstance(e, PlanEntry) else PlanEntry(*e) for e in plans]
        self._check_unit(configs, entries)
        stored = self.index.existing(PlanRecord, (e.record.plan_id for e in entries))
        new = [e for e in entries if e.record.plan_id not in stored]
        traced = [e for e in new if e.trajectory is not None]
        written = None
        if traced:
            rel = unit_file((e.record.family for e in traced), (e.record.plan_id for e in traced))
            items = [FilePlan(e.record.plan_id, e.trajectory, e.plan) for e in traced if e.trajectory is not None]
            written = write_file(self.root, rel, items)
        rows = [e.record for e in new]
        if written is not None:
            located = {w.plan_id: w for w in written.plans}
            rows = [_locate(r, written.record.file, located.get(r.plan_id)) for r in rows]
        try:
            with self.index.transaction() as conn:
                self.index.insert_ignore(conn, list(configs))
                if written is not None:
                    self.index.insert_ignore(conn, [written.record])
                self.index.insert_ignore(conn, rows)
        except IntegrityError as exc:
            raise DatasetError(f"the index refused the unit: {exc.orig}") from exc
        return None if written is None else written.record

    def _check_unit(self, configs: Sequence[ConfigurationRecord], entries: list[PlanEntry]) -> None:
        ids = [e.record.plan_id for e in entries]
        if len(set(ids)) != len(ids):
            raise StoreInputError("a unit lists the same plan twice; plan ids must be unique within a unit")
        for e in entries:
            r = e.record
            if r.file is not None:
                raise StoreInputError(f"plan {r.plan_id}: file, row_group and sha256 are set by the store; leave them")
            if e.trajectory is not None and r.makespan is not None and r.makespan != e.trajectory.makespan:
                raise StoreInputError(
                    f"plan {r.plan_id}: makespan {r.makespan} but the trajectory has {e.trajectory.steps} steps "
                    f"(makespan {e.trajectory.makespan})"
                )
        in_unit = {c.configuration_id for c in configs}
        needed = {e.record.configuration_id for e in entries} - in_unit
        missing = needed - self.index.existing(ConfigurationRecord, needed)
        if missing:
            raise StoreInputError(f"plans refer to configurations neither in the unit nor stored: {sorted(missing)}")
        parents = {e.record.parent_plan_id for e in entries if e.record.parent_plan_id is not None} - set(ids)
        missing = parents - self.index.existing(PlanRecord, parents)
        if missing:
            raise StoreInputError(f"re-plans refer to parent plans neither in the unit nor stored: {sorted(missing)}")

    # --- reads ---

    def get_plan(self, plan_id: str) -> PlanRecord:
        plan = self.index.get(PlanRecord, plan_id)
        if plan is None:
            raise NotFoundError("plan", plan_id)
        return plan

    def get_configuration(self, configuration_id: str) -> ConfigurationRecord:
        config = self.index.get(ConfigurationRecord, configuration_id)
        if config is None:
            raise NotFoundError("configuration", configuration_id)
        return config

    def get_file(self, file: str) -> FileRecord:
        record = self.index.get(FileRecord, file)
        if record is None:
            raise NotFoundError("file", file)
        return record

    def list_plans(self, filters: PlanFilter | None = None, limit: int = 100, offset: int = 0) -> list[PlanRecord]:
        return queries.list_plans(self.index, filters, limit, offset)

    def count_plans(self, filters: PlanFilter | None = None) -> int:
        return queries.count_plans(self.index, filters)

    def stats(self) -> DatasetStats:
        return queries.stats(self.index)

    def trajectory_path(self, plan_id: str) -> Path:
        """The file holding the plan's trajectory (for downloads by plan id)."""
        plan = self.get_plan(plan_id)
        if plan.file is None:
            raise NotFoundError("trajectory of plan", plan_id)
        return resolve(self.root, plan.file)

    def _open_file(self, plan: PlanRecord) -> TrajectoryFile:
        if plan.file is None:
            raise NotFoundError("trajectory of plan", plan.plan_id)
        path = resolve(self.root, plan.file)
        if not path.is_file():
            raise CorruptDataError(f"plan {plan.plan_id}: its file {plan.file} is missing; run verify")
        return TrajectoryFile(path)

    def read_trajectory(self, plan_id: str) -> Trajectory:
        """The plan's trajectory, checked against the digest in the index."""
        plan = self.get_plan(plan_id)
        tf = self._open_file(plan)
        assert plan.row_group is not None  # set together with file
        traj = tf.trajectory(plan_id, plan.row_group)
        if trajectory_sha256(traj) != plan.sha256:
            raise CorruptDataError(f"plan {plan_id}: the trajectory in {plan.file} does not match its sha256")
        return traj

    def read_plan(self, plan_id: str) -> Plan | None:
        """The plan's timed actions as written with its trajectory (None when none were given)."""
        return self._open_file(self.get_plan(plan_id)).plan(plan_id)

    # --- tools ---

    def verify(self, sweep_after_s: float = SWEEP_AFTER_S, deep: bool = False) -> VerifyReport:
        return verify(self.index, self.root, sweep_after_s, deep)

    def export_tapas(self, plan_id: str, out_dir: Path) -> Path:
        """Write the seven TAPAS elements of a plan to ``out_dir/<plan_id>/``; returns that folder."""
        plan = self.get_plan(plan_id)
        if plan.file is None:
            raise StoreInputError(f"plan {plan_id} has status {plan.status} and no trajectory; nothing to export")
        configuration = self.get_configuration(plan.configuration_id)
        tf = self._open_file(plan)
        return export.export_tapas(Path(out_dir), plan, configuration, self.read_trajectory(plan_id), tf.plan(plan_id))

    # --- jobs ---

    def create_job(
        self, kind: str, params: dict[str, Any], total: int = 0, job_id: str | None = None
    ) -> JobRecord:
        return jobs.create_job(self.index, kind, params, total, job_id)

    def get_job(self, job_id: str) -> JobRecord:
        return jobs.get_job(self.index, job_id)

    def update_job(
        self,
        job_id: str,
        *,
        state: str | None = None,
        done: int | None = None,
        total: int | None = None,
        error: str | None = None,
    ) -> JobRecord:
        return jobs.update_job(self.index, job_id, state=state, done=done, total=total, error=error)

    def list_jobs(
        self, state: str | None = None, kind: str | None = None, limit: int = 100, offset: int = 0
    ) -> list[JobRecord]:
        return jobs.list_jobs(self.index, state, kind, limit, offset)


def _locate(record: PlanRecord, file: str, written: WrittenPlan | None) -> PlanRecord:
    if written is None:
        return record
    return record.model_copy(update={"file": file, "row_group": written.row_group, "sha256": written.sha256})


def open_store(settings: Settings | None = None, **overrides: Any) -> DatasetStore:
    """An open store for ``settings`` (or the environment's, with ``overrides``)."""
    return DatasetStore(settings or get_settings(**overrides)).open()


__all__ = ["DatasetStore", "PlanEntry", "open_store"]
