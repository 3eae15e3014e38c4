"""``/jobs``: submit a drop-and-replan job (202), follow its progress, list and cancel jobs.

The job row is committed before the job is enqueued; the same inputs give the same job id, so a
resubmission finds the stored job (and enqueues it again while it is still queued).
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path, Query, Response

from api.deps import DispatcherDep, StoreDep, TokenDep
from api.models import JobOut, JobRequest, Page
from api.routes.scenes import checked
from schemas.records import JobRecord, JobState
from services.dataset import jobs
from services.dataset.store import DatasetStore
from services.pipeline.params import JOB_KIND, GenerateParams, planned_units

router = APIRouter(tags=["jobs"])
START_JOB = "retamp.start_job"
JobId = Annotated[str, Path(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]


def _params(request: JobRequest, store: DatasetStore) -> GenerateParams:
    common: dict[str, Any] = {
        "drops": request.drops, "plans": request.plans, "depth": request.depth, "seed": request.seed,
        "budget_s": request.budget_s,
    }
    if request.family is not None:
        from services.scenes.registry import get_family
        from services.scenes.sampling import configure

        counts = {k: v for k, v in (("robots", request.robots), ("objects", request.objects)) if v is not None}
        configure(get_family(request.family), **counts)  # refuses counts outside the family's limits
        return GenerateParams(family=request.family, configs=request.configs, robots=request.robots,
                              objects=request.objects, **common)
    if request.scene is not None:
        from schemas.records import ConfigurationRecord

        record = ConfigurationRecord.from_scene(checked(request.scene))
        store.write_unit([record], [])
    else:
        assert request.scene_id is not None
        record = store.get_configuration(request.scene_id)
    return GenerateParams(family=record.family, roots=(record.configuration_id,), **common)


def _out(job: JobRecord) -> JobOut:
    return JobOut.of(job, jobs.job_params(job))


@router.post("/jobs", status_code=202, dependencies=[TokenDep], response_model=JobOut)
def submit_job(request: JobRequest, store: StoreDep, dispatcher: DispatcherDep, response: Response) -> JobOut:
    """Store the job, then enqueue it; 202 with the job (its ``id`` for ``GET /jobs/{id}``)."""
    params = _params(request, store)
    job = store.create_job(JOB_KIND, params.to_json(), total=planned_units(params))
    if job.state == "queued":
        try:
            dispatcher.submit(START_JOB, job.job_id)
        except Exception as exc:
            detail = f"job {job.job_id} is stored but the broker refused it ({exc}); submit it again"
            raise HTTPException(503, detail) from exc
    response.headers["Location"] = f"/jobs/{job.job_id}"
    return _out(job)


@router.get("/jobs", response_model=Page[JobOut])
def list_jobs(
    store: StoreDep,
    state: JobState | None = None,
    limit: Annotated[int, Query(ge=1, le=jobs.MAX_PAGE)] = 50,
    offset: Annotated[int, Query(ge=0)] = 0,
) -> Page[JobOut]:
    """Jobs, newest first."""
    rows = jobs.list_jobs(store.index, state=state, limit=limit, offset=offset)
    return Page[JobOut](items=[_out(j) for j in rows], limit=limit, offset=offset)


@router.get("/jobs/{job_id}", response_model=JobOut)
def get_job(job_id: JobId, store: StoreDep) -> JobOut:
    """State, progress (``done`` of ``total`` units) and the error of a failed job."""
    return _out(_generate_job(store, job_id))


@router.post("/jobs/{job_id}/cancel", dependencies=[TokenDep], response_model=JobOut)
def cancel_job(job_id: JobId, store: StoreDep) -> JobOut:
    """Cancel a queued or running job: units not yet started do nothing (409 for a finished job)."""
    _generate_job(store, job_id)
    return _out(jobs.cancel_job(store.index, job_id))


def _generate_job(store: DatasetStore, job_id: str) -> JobRecord:
    job = store.get_job(job_id)
    if job.kind in jobs.HIDDEN_KINDS:
        from services.dataset.errors import NotFoundError

        raise NotFoundError("job", job_id)
    return job
