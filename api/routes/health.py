"""``/healthz`` (the process answers) and ``/readyz`` (the index and the broker answer)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from sqlalchemy import text

from api.deps import DispatcherDep, StoreDep

router = APIRouter(tags=["health"])


@router.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/readyz", responses={503: {"description": "the index or the broker does not answer"}})
def readyz(store: StoreDep, dispatcher: DispatcherDep) -> JSONResponse:
    checks: dict[str, Any] = {}
    try:
        with store.index.engine.connect() as conn:
            conn.execute(text("select 1"))
        checks["index"] = "ok"
    except Exception as exc:
        checks["index"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
    try:
        dispatcher.check()
        checks["broker"] = "ok"
    except Exception as exc:
        checks["broker"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
    ready = all(v == "ok" for v in checks.values())
    return JSONResponse({"status": "ready" if ready else "not ready", **checks}, status_code=200 if ready else 503)
