"""The one exception root of retamp. Messages say what is wrong and what is allowed."""

from __future__ import annotations

from collections.abc import Iterable


class RetampError(Exception):
    """Base of every error retamp raises on purpose."""


class InvalidInputError(RetampError, ValueError):
    """Input that does not fit the schema or the domain."""


class UnknownNameError(InvalidInputError, KeyError):
    """A name looked up in a registry that does not hold it."""

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.known = sorted(known)
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(self.known)}")

    def __str__(self) -> str:
        return str(self.args[0])


class InfeasibleSceneError(RetampError):
    """A scene that cannot be planned: its report lists every reason."""

    def __init__(self, reasons: list[str]) -> None:
        self.reasons = reasons
        super().__init__("infeasible scene: " + "; ".join(reasons))


class SamplingError(RetampError):
    """No feasible scene was found within the allowed number of tries."""


class AssetError(RetampError):
    """A model file that should ship with an installed package is missing."""
