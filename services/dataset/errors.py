"""Errors of the dataset store, under the one retamp root."""

from __future__ import annotations

from retamp.errors import InvalidInputError, RetampError


class DatasetError(RetampError):
    """The data folder or the index is not in the state the store expects."""


class LayoutVersionError(DatasetError):
    """A data folder or file written with another on-disk layout version."""


class CorruptDataError(DatasetError):
    """A stored file or row does not match what the index says about it."""


class NotFoundError(DatasetError, LookupError):
    """No stored row with that id."""

    def __init__(self, kind: str, key: str) -> None:
        self.kind = kind
        self.key = key
        super().__init__(f"no {kind} with id {key!r} in the index")


class StoreInputError(InvalidInputError):
    """Input the store refuses (what is wrong is in the message)."""
