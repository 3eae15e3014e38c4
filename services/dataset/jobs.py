"""Job rows: the SQL index is the source of truth of background work (commit the row, then enqueue).

A job's progress is counted here, not in the broker: each finished unit of work adds its units to
``done`` in the same transaction that inserts the unit's marker row (kind ``unit``, id a hash of job and
unit), so a unit that runs twice counts once. The unit that brings ``done`` to ``total`` ends the job.
States move queued → running → done, or to cancelled or failed; a finished job stays as it is.

Each start of a unit is counted too (kind ``attempt``, ``done`` holding the count, removed when the unit
finishes), so a message whose worker is killed every time it runs can be recognised and its job failed.
"""

from __future__ import annotations

import json
from datetime import datetime
from typing import Any

from pydantic import ValidationError
from sqlalchemy import delete, func, select, update
from sqlalchemy.dialects import postgresql, sqlite

from schemas.records import JOB_STATES, JobRecord, canonical_json, job_id_for, sha256_hex, utc_now
from services.dataset.errors import NotFoundError, StoreInputError
from services.dataset.index import SqlIndex
from services.dataset.tables import table_of, to_row

MAX_PAGE = 1000
UNIT_KIND = "unit"
"""Kind of the marker rows of finished units (left out of job listings)."""
ATTEMPT_KIND = "attempt"
"""Kind of the rows counting the starts of an unfinished unit (left out of job listings)."""
HIDDEN_KINDS = (UNIT_KIND, ATTEMPT_KIND)
ACTIVE_STATES = ("queued", "running")
FINAL_STATES = ("done", "failed", "cancelled")


class JobStateError(StoreInputError):
    """An operation the job's current state does not allow."""


def create_job(
    index: SqlIndex, kind: str, params: dict[str, Any], total: int = 0, job_id: str | None = None
) -> JobRecord:
    """Insert a queued job; its id defaults to a hash of kind and params, and a job already stored under
    that id is returned as it is (so submitting twice yields one row)."""
    try:
        job = JobRecord(
            job_id=job_id or job_id_for(kind, params), kind=kind, params=canonical_json(params), total=total
        )
    except ValidationError as exc:
        raise StoreInputError(f"invalid job: {exc}") from None
    with index.transaction() as conn:
        index.insert_ignore(conn, [job])
    return get_job(index, job.job_id)


def get_job(index: SqlIndex, job_id: str) -> JobRecord:
    job = index.get(JobRecord, job_id)
    if job is None:
        raise NotFoundError("job", job_id)
    return job


def update_job(
    index: SqlIndex,
    job_id: str,
    *,
    state: str | None = None,
    done: int | None = None,
    total: int | None = None,
    error: str | None = None,
) -> JobRecord:
    """Set the given fields of a job (``updated`` is set to now) and return the stored row."""
    if state is not None and state not in JOB_STATES:
        raise StoreInputError(f"unknown job state {state!r}; allowed: {', '.join(JOB_STATES)}")
    for name, value in (("done", done), ("total", total)):
        if value is not None and value < 0:
            raise StoreInputError(f"job {name} is {value}; it must be at least 0")
    values: dict[str, Any] = {"updated": utc_now()}
    given: dict[str, Any] = {"state": state, "done": done, "total": total, "error": error}
    values.update({name: value for name, value in given.items() if value is not None})
    table = table_of(JobRecord)
    with index.transaction() as conn:
        result = conn.execute(update(table).where(table.c.job_id == job_id).values(**values))
    if result.rowcount == 0:
        raise NotFoundError("job", job_id)
    return get_job(index, job_id)


def list_jobs(
    index: SqlIndex, state: str | None = None, kind: str | None = None, limit: int = 100, offset: int = 0
) -> list[JobRecord]:
    """Jobs, newest first (ties by id), optionally of one state and kind."""
    if not 1 <= limit <= MAX_PAGE or offset < 0:
        raise StoreInputError(f"limit must be in [1, {MAX_PAGE}] and offset at least 0; got {limit}, {offset}")
    table = table_of(JobRecord)
    stmt = select(table)
    if kind not in HIDDEN_KINDS:
        stmt = stmt.where(table.c.kind.not_in(HIDDEN_KINDS))
    if state is not None:
        stmt = stmt.where(table.c.state == state)
    if kind is not None:
        stmt = stmt.where(table.c.kind == kind)
    stmt = stmt.order_by(table.c.created.desc(), table.c.job_id).limit(limit).offset(offset)
    return index.fetch(JobRecord, stmt)


def count_by_state(index: SqlIndex) -> dict[str, int]:
    """Number of jobs in each state (every state listed, markers left out)."""
    table = table_of(JobRecord)
    stmt = select(table.c.state, func.count()).where(table.c.kind.not_in(HIDDEN_KINDS)).group_by(table.c.state)
    counts = dict.fromkeys(JOB_STATES, 0)
    counts.update({state: int(n) for state, n in index.rows(stmt)})
    return counts


def job_params(job: JobRecord) -> dict[str, Any]:
    params: dict[str, Any] = json.loads(job.params)
    return params


def start_job(index: SqlIndex, job_id: str) -> JobRecord:
    """Move a queued job to running; a job in any other state is returned as it is."""
    table = table_of(JobRecord)
    with index.transaction() as conn:
        conn.execute(
            update(table).where(table.c.job_id == job_id, table.c.state == "queued").values(
                state="running", updated=utc_now()
            )
        )
    return get_job(index, job_id)


def complete_unit(
    index: SqlIndex, job_id: str, unit: str, units: int = 1, attempt: str | None = None
) -> JobRecord:
    """Count a finished unit of work (worth ``units`` of ``total``) once, however often it runs; with
    ``attempt``, also forget the starts of that unit (see :func:`end_attempt`).

    The marker insert, the increment, the move to ``done`` (when ``done`` reaches ``total``) and the removal
    of the start count are one transaction; ``done = done + units`` is computed by the database, so
    concurrent workers lose nothing.
    """
    if units < 0:
        raise StoreInputError(f"a unit counts {units}; it must count at least 0")
    get_job(index, job_id)
    marker = JobRecord(
        job_id=sha256_hex(UNIT_KIND, job_id, unit), kind=UNIT_KIND, params=canonical_json({"job": job_id, "unit": unit})
    )
    table = table_of(JobRecord)
    with index.transaction() as conn:
        dialect_insert = postgresql.insert if conn.dialect.name == "postgresql" else sqlite.insert
        insert = dialect_insert(table).values(**to_row(marker)).on_conflict_do_nothing().returning(table.c.job_id)
        if conn.execute(insert).first() is not None:  # the marker is new: this unit was not counted yet
            now = utc_now()
            conn.execute(update(table).where(table.c.job_id == job_id).values(done=table.c.done + units, updated=now))
            conn.execute(
                update(table)
                .where(table.c.job_id == job_id, table.c.state == "running", table.c.done >= table.c.total)
                .values(state="done", updated=now)
            )
        if attempt is not None:
            conn.execute(delete(table).where(table.c.job_id == _attempt_id(job_id, attempt)))
    return get_job(index, job_id)


def cancel_job(index: SqlIndex, job_id: str) -> JobRecord:
    """Cancel a queued or running job: its pending units do nothing. A finished job cannot be cancelled."""
    table = table_of(JobRecord)
    with index.transaction() as conn:
        result = conn.execute(
            update(table)
            .where(table.c.job_id == job_id, table.c.state.in_(ACTIVE_STATES), table.c.kind.not_in(HIDDEN_KINDS))
            .values(state="cancelled", updated=utc_now())
        )
    job = get_job(index, job_id)
    if result.rowcount == 0 and job.state != "cancelled":
        raise JobStateError(f"job {job_id} is {job.state}; only a queued or running job can be cancelled")
    return job


def fail_job(index: SqlIndex, job_id: str, error: str) -> JobRecord:
    """Mark a queued or running job failed with ``error``; a finished job keeps its state."""
    table = table_of(JobRecord)
    with index.transaction() as conn:
        conn.execute(
            update(table)
            .where(table.c.job_id == job_id, table.c.state.in_(ACTIVE_STATES))
            .values(state="failed", error=error[:2000], updated=utc_now())
        )
    return get_job(index, job_id)


def _attempt_id(job_id: str, unit: str) -> str:
    return sha256_hex(ATTEMPT_KIND, job_id, unit)


def begin_attempt(index: SqlIndex, job_id: str, unit: str) -> int:
    """Count one start of ``unit``; returns its starts since it last finished (1 for the first)."""
    row = JobRecord(
        job_id=_attempt_id(job_id, unit), kind=ATTEMPT_KIND, params=canonical_json({"job": job_id, "unit": unit}),
        done=1,
    )
    table = table_of(JobRecord)
    again = {"done": table.c.done + 1, "updated": utc_now()}
    with index.transaction() as conn:
        dialect_insert = postgresql.insert if conn.dialect.name == "postgresql" else sqlite.insert
        upsert = (
            dialect_insert(table)
            .values(**to_row(row))
            .on_conflict_do_update(index_elements=[table.c.job_id], set_=again)
            .returning(table.c.done)
        )
        starts = conn.execute(upsert).scalar_one()
    return int(starts)


def end_attempt(index: SqlIndex, job_id: str, unit: str) -> None:
    """Forget the starts of ``unit``: it finished (a later run, e.g. of a resumed job, counts from one)."""
    table = table_of(JobRecord)
    with index.transaction() as conn:
        conn.execute(delete(table).where(table.c.job_id == _attempt_id(job_id, unit)))


def claim_stale(index: SqlIndex, kind: str, before: datetime) -> list[str]:
    """Ids of the queued or running jobs of ``kind`` last updated before ``before``, each claimed by setting
    ``updated`` to now: of several processes claiming at once, one gets each job, and a job is claimed again
    only once it has again gone without progress since ``before``."""
    table = table_of(JobRecord)
    stale = (table.c.state.in_(ACTIVE_STATES), table.c.kind == kind, table.c.updated < before)
    with index.transaction() as conn:
        candidates = list(conn.execute(select(table.c.job_id).where(*stale).order_by(table.c.created)).scalars())
    claimed: list[str] = []
    for job_id in candidates:
        with index.transaction() as conn:
            result = conn.execute(update(table).where(table.c.job_id == job_id, *stale).values(updated=utc_now()))
        if result.rowcount == 1:
            claimed.append(job_id)
    return claimed
