"""``/plans``: the dataset, filtered and paged; one plan; its trajectory as Parquet, Arrow IPC or JSON."""

from __future__ import annotations

import io
from typing import Annotated, Literal

import pyarrow as pa
import pyarrow.parquet as pq
from fastapi import APIRouter, Path, Query, Response
from fastapi.responses import JSONResponse
from pydantic import Field

from api.deps import StoreDep
from api.models import Page
from schemas.records import HEX64, PlanFilter, PlanRecord
from services.dataset.arrow import trajectory_table
from services.dataset.queries import MAX_PAGE

router = APIRouter(tags=["plans"])
PlanId = Annotated[str, Path(pattern=HEX64, description="a plan id (64 hex digits)")]
MEDIA = {
    "parquet": "application/vnd.apache.parquet",
    "arrow": "application/vnd.apache.arrow.stream",
    "json": "application/json",
}


class PlanQuery(PlanFilter):
    """The dataset filters with paging."""

    limit: int = Field(default=100, ge=1, le=MAX_PAGE)
    offset: int = Field(default=0, ge=0)


@router.get("/plans", response_model=Page[PlanRecord])
def list_plans(query: Annotated[PlanQuery, Query()], store: StoreDep) -> Page[PlanRecord]:
    """Plans matching every given filter, with the count of all that match."""
    filters = PlanFilter(**query.model_dump(exclude={"limit", "offset"}))
    items = store.list_plans(filters, limit=query.limit, offset=query.offset)
    return Page[PlanRecord](items=items, limit=query.limit, offset=query.offset, total=store.count_plans(filters))


@router.get("/plans/{plan_id}", response_model=PlanRecord)
def get_plan(plan_id: PlanId, store: StoreDep) -> PlanRecord:
    return store.get_plan(plan_id)


@router.get(
    "/plans/{plan_id}/trajectory",
    responses={200: {"content": {m: {} for m in MEDIA.values()}, "description": "the plan's time steps"}},
)
def get_trajectory(
    plan_id: PlanId, store: StoreDep, format: Literal["parquet", "arrow", "json"] = "parquet"
) -> Response:
    """The plan's trajectory (one row per time step, the columns of the dataset's Parquet files)."""
    traj = store.read_trajectory(plan_id)
    table = trajectory_table(plan_id, traj)
    if format == "json":
        doc = {"plan_id": plan_id, "robot_ids": list(traj.robot_ids), "object_ids": list(traj.object_ids),
               "rows": table.to_pylist()}
        return JSONResponse(doc)
    sink = io.BytesIO()
    if format == "parquet":
        pq.write_table(table, sink)
    else:
        with pa.ipc.new_stream(sink, table.schema) as writer:
            writer.write_table(table)
    headers = {"Content-Disposition": f'attachment; filename="{plan_id}.{format}"'}
    return Response(sink.getvalue(), media_type=MEDIA[format], headers=headers)
