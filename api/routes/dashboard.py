"""The admin dashboard (``/dashboard``, ``/`` redirects to it) and the dataset's makespan histograms as PNG.

Read-only, like the other reads: no token.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Path, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from api import dashboard
from api.deps import StoreDep
from api.plots import PlotCache
from retamp import __version__
from services.dataset import jobs
from services.learning import registry

router = APIRouter(tags=["dashboard"])
JOBS_SHOWN = 50
MODELS_SHOWN = 20
PlotName = Annotated[str, Path(min_length=1, max_length=64, pattern=r"^[a-z0-9_]+$")]


@router.get("/", include_in_schema=False)
def root() -> RedirectResponse:
    return RedirectResponse("/dashboard", status_code=307)


@router.get("/dashboard", response_class=HTMLResponse)
def show(store: StoreDep) -> HTMLResponse:
    """Jobs with their progress, counts by state, the dataset per family with its histograms, the models."""
    body = dashboard.page(
        version=__version__,
        jobs=jobs.list_jobs(store.index, limit=JOBS_SHOWN),
        job_counts=jobs.count_by_state(store.index),
        stats=store.stats(),
        models=dashboard.model_outs(registry.list_models(store, None, MODELS_SHOWN, 0)),
    )
    return HTMLResponse(body)


@router.get(
    "/stats/plots/{name}.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}}, 404: {"description": "no such plot (the known names are listed)"}},
)
def plot(name: PlotName, store: StoreDep, request: Request) -> Response:
    """A makespan histogram: ``makespan_<family>`` (plans, and full re-plans) or ``makespan_families``."""
    cache: PlotCache = request.app.state.plots
    pngs = cache.get(store)
    if name not in pngs:
        known = ", ".join(sorted(pngs)) or "none yet: the index holds no successful plans"
        raise HTTPException(404, f"no plot {name!r}; known: {known}")
    return Response(pngs[name], media_type="image/png", headers={"Cache-Control": "no-cache"})
