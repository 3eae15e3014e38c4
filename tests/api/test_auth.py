"""Writes and admin operations need the token; the server refuses the default token outside development."""

from __future__ import annotations

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient

from api.app import ROUTERS, create_app
from api.deps import require_token
from retamp.errors import InvalidInputError
from retamp.settings import DEVELOPMENT_TOKEN, Settings
from tests.api.conftest import TINY_SCENE

COMPUTE_ONLY = {"/rank"}
"""POST routes that compute an answer and store nothing; open like the reads."""


def _guarded(route: APIRoute) -> bool:
    return any(d.call is require_token for d in route.dependant.dependencies)


def test_every_route_that_is_not_a_read_needs_the_token() -> None:
    routes = [r for router in ROUTERS for r in router.routes if isinstance(r, APIRoute)]
    writes = [r for r in routes if (r.methods or set()) - {"GET", "HEAD"}]
    assert {r.path for r in writes} >= {"/scenes", "/jobs", "/jobs/{job_id}/cancel"}
    assert [r.path for r in writes if not _guarded(r) and r.path not in COMPUTE_ONLY] == []


@pytest.mark.parametrize("headers", [{}, {"Authorization": "Bearer wrong"}, {"Authorization": "Basic dGVzdA=="}])
@pytest.mark.parametrize(("path", "body"), [("/scenes", TINY_SCENE), ("/jobs", {}), ("/jobs/x/cancel", None)])
def test_writes_without_the_token_are_401(
    client: TestClient, headers: dict[str, str], path: str, body: object
) -> None:
    r = client.post(path, json=body, headers=headers)
    assert r.status_code == 401
    assert "token" in r.json()["detail"] or "Bearer" in r.json()["detail"]
    assert r.headers["www-authenticate"] == "Bearer"


def test_reads_need_no_token(client: TestClient) -> None:
    for path in ("/healthz", "/readyz", "/stats", "/plans", "/jobs", "/docs", "/openapi.json"):
        assert client.get(path).status_code == 200, path


def test_the_default_token_is_refused_outside_development() -> None:
    with pytest.raises(InvalidInputError, match="RETAMP_API_TOKEN"):
        create_app(Settings(environment="production", api_token=DEVELOPMENT_TOKEN))
    with pytest.raises(InvalidInputError, match="allowed: development, production"):
        create_app(Settings(environment="staging", api_token="secret"))
    create_app(Settings(environment="production", api_token="secret"))
