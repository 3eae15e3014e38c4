"""The retamp API: ``create_app(settings)`` builds it; OpenAPI docs at ``/docs``.

Routers live in ``api/routes/``, one per resource, and :data:`ROUTERS` lists them. Registering a new
router is one line: import its module here and append ``module.router`` to ``ROUTERS`` (e.g.
``rank.router`` for ``api/routes/rank.py``). A route that writes or administers takes
``dependencies=[TokenDep]`` from ``api.deps``; tests walk the route table for it.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from api import errors
from api.deps import Dispatcher
from api.limits import MAX_BODY_BYTES, BodyCap
from api.plots import PlotCache
from api.routes import dashboard, health, jobs, models, plans, rank, scenes, stats
from retamp import __version__
from retamp.errors import InvalidInputError
from retamp.settings import DEVELOPMENT_TOKEN, Settings, get_settings
from services.dataset.store import DatasetStore

ROUTERS = (
    health.router, scenes.router, jobs.router, plans.router, stats.router, rank.router, models.router,
    dashboard.router,
)
ENVIRONMENTS = ("development", "production")


def check_settings(settings: Settings) -> None:
    """Refuse to serve with the default token outside development."""
    if settings.environment not in ENVIRONMENTS:
        raise InvalidInputError(f"environment is {settings.environment!r}; allowed: {', '.join(ENVIRONMENTS)}")
    if settings.environment != "development" and settings.api_token == DEVELOPMENT_TOKEN:
        raise InvalidInputError(
            f"RETAMP_API_TOKEN is the development default and RETAMP_ENVIRONMENT is {settings.environment!r}; "
            "set a secret token"
        )


def create_app(settings: Settings | None = None, dispatcher: Dispatcher | None = None) -> FastAPI:
    """The API on the store of ``settings``; work is sent through ``dispatcher`` (default: Celery)."""
    settings = settings or get_settings()
    check_settings(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.store = DatasetStore(settings).open()
        if dispatcher is None:
            from workers.app import create_celery
            from workers.dispatch import CeleryDispatcher

            app.state.dispatcher = CeleryDispatcher(create_celery(settings))
        else:
            app.state.dispatcher = dispatcher
        try:
            yield
        finally:
            app.state.store.close()

    app = FastAPI(
        title="retamp",
        version=__version__,
        description="Dataset generation for multi-robot task and motion re-planning: scenes, drop-and-replan "
        "jobs, the plan dataset and its trajectories.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.plots = PlotCache()
    errors.install(app)
    app.add_middleware(BodyCap, limit=MAX_BODY_BYTES)

    for router in ROUTERS:
        app.include_router(router)
    return app
