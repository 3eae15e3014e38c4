"""Job rows: the SQL index is the source of truth of background work (commit the row, then enqueue)."""

from __future__ import annotations

import json
from typing import Any

from pydantic import ValidationError
from sqlalchemy import select, update

from schemas.records import JOB_STATES, JobRecord, canonical_json, job_id_for, utc_now
from services.dataset.errors import NotFoundError, StoreInputError
from services.dataset.index import SqlIndex
from services.dataset.tables import table_of

MAX_PAGE = 1000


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
    if state is not None:
        stmt = stmt.where(table.c.state == state)
    if kind is not None:
        stmt = stmt.where(table.c.kind == kind)
    stmt = stmt.order_by(table.c.created.desc(), table.c.job_id).limit(limit).offset(offset)
    return index.fetch(JobRecord, stmt)


def job_params(job: JobRecord) -> dict[str, Any]:
    params: dict[str, Any] = json.loads(job.params)
    return params
