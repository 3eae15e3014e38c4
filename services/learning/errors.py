"""Errors of the makespan model, under the one retamp root."""

from __future__ import annotations

from retamp.errors import RetampError


class ModelError(RetampError):
    """The model registry or a model file is not in the state the caller expects."""


class NoActiveModelError(ModelError, LookupError):
    """No model is active for a scope (train one first)."""

    def __init__(self, scope: str) -> None:
        self.scope = scope
        super().__init__(f"no active model for scope {scope!r}; train one with `retamp train --scope {scope}`")


class ModelNotFoundError(ModelError, LookupError):
    """No registered model with that version."""

    def __init__(self, version: str) -> None:
        self.version = version
        super().__init__(f"no model with version {version!r} in the registry")


class ModelIntegrityError(ModelError):
    """A weights file that is missing or whose sha256 does not match the registry: never loaded."""


class StaleFeaturesError(ModelError):
    """A model trained on columns whose meaning has changed since: it would rank by inputs it never saw."""
