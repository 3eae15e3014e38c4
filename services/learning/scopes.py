"""Model scopes: one per scene family (eq. 3.2) and ``unified`` over all families (eq. 3.3)."""

from __future__ import annotations

from retamp.errors import UnknownNameError
from schemas import FAMILIES

UNIFIED = "unified"
SCOPES: tuple[str, ...] = (*FAMILIES, UNIFIED)


def check_scope(scope: str) -> str:
    if scope not in SCOPES:
        raise UnknownNameError("model scope", scope, SCOPES)
    return scope


def is_unified(scope: str) -> bool:
    return check_scope(scope) == UNIFIED


def families_of(scope: str) -> tuple[str, ...]:
    """The families whose plans a model of ``scope`` trains on."""
    return FAMILIES if is_unified(scope) else (scope,)
