"""The one mapping of retamp's errors to HTTP status codes; every body says what is wrong.

Bodies are ``{"detail": message}``, and for schema errors also ``{"errors": [{"loc", "msg"}, …]}``.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.exceptions import HTTPException

from retamp.errors import InfeasibleSceneError, InvalidInputError, RetampError, SamplingError
from services.dataset.errors import CorruptDataError, DatasetError, NotFoundError
from services.dataset.jobs import JobStateError
from services.learning.errors import StaleFeaturesError

STATUS: tuple[tuple[type[Exception], int], ...] = (
    (NotFoundError, 404),
    (JobStateError, 409),
    (StaleFeaturesError, 409),
    (InvalidInputError, 422),
    (InfeasibleSceneError, 422),
    (SamplingError, 422),
    (CorruptDataError, 500),
    (DatasetError, 503),
    (RetampError, 500),
)


def status_of(exc: Exception) -> int:
    for kind, status in STATUS:
        if isinstance(exc, kind):
            return status
    return 500


def describe(errors: list[Any]) -> list[dict[str, str]]:
    """Pydantic/FastAPI errors as ``{"loc": "body.objects.0.size", "msg": …}``."""
    out = []
    for e in errors:
        loc = ".".join(str(p) for p in e.get("loc", ())) or "(root)"
        out.append({"loc": loc, "msg": str(e.get("msg", "invalid"))})
    return out


def validation_response(errors: list[Any]) -> JSONResponse:
    described = describe(errors)
    summary = "; ".join(f"{e['loc']}: {e['msg']}" for e in described)
    return JSONResponse(status_code=422, content={"detail": f"invalid request: {summary}", "errors": described})


async def _request_validation(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return validation_response(list(exc.errors()))


async def _pydantic_validation(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ValidationError)
    return validation_response(list(exc.errors()))


async def _retamp(_request: Request, exc: Exception) -> JSONResponse:
    return JSONResponse(status_code=status_of(exc), content={"detail": str(exc)})


async def _http(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, HTTPException)
    return JSONResponse(status_code=exc.status_code, content={"detail": exc.detail}, headers=exc.headers)


def install(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _request_validation)
    app.add_exception_handler(ValidationError, _pydantic_validation)
    app.add_exception_handler(RetampError, _retamp)
    app.add_exception_handler(HTTPException, _http)
