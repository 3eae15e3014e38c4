"""Typed dependencies of the routes: the settings, the dataset store, the task sender, the token check.

They only read the app's state, so they are coroutines: FastAPI runs a plain function dependency in its
thread pool, a hop per dependency per request that costs more than the dependency itself."""

from __future__ import annotations

import hmac
from typing import Annotated, Protocol

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from retamp.settings import Settings
from services.dataset.store import DatasetStore


class Dispatcher(Protocol):
    """Sends background work; ``check`` raises when the broker cannot be reached."""

    def submit(self, name: str, *args: object) -> None: ...

    def check(self) -> None: ...


async def get_settings_dep(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_store(request: Request) -> DatasetStore:
    store: DatasetStore = request.app.state.store
    return store


async def get_dispatcher(request: Request) -> Dispatcher:
    dispatcher: Dispatcher = request.app.state.dispatcher
    return dispatcher


_bearer = HTTPBearer(auto_error=False, description="RETAMP_API_TOKEN, for writes and admin operations")


async def require_token(
    request: Request, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> None:
    """Writes and admin operations need ``Authorization: Bearer <RETAMP_API_TOKEN>``."""
    expected: str = request.app.state.settings.api_token
    challenge = {"WWW-Authenticate": "Bearer"}
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise HTTPException(401, "this operation needs 'Authorization: Bearer <token>'", challenge)
    if not hmac.compare_digest(credentials.credentials.encode(), expected.encode()):
        raise HTTPException(401, "the bearer token is not the server's RETAMP_API_TOKEN", challenge)


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
StoreDep = Annotated[DatasetStore, Depends(get_store)]
DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]
TokenDep = Depends(require_token)
"""Put in a route's ``dependencies=[TokenDep]``; tests walk the route table for it."""
