"""The registry of scene families: ``random``, ``husky``, ``conveyor``, ``shelf`` (DESIGN.md, thesis §3.1.1)."""

from __future__ import annotations

from types import MappingProxyType

from retamp.errors import UnknownNameError
from services.scenes.families.base import FamilyConfig, PlacementError, SceneFamily
from services.scenes.families.conveyor import ConveyorFamily
from services.scenes.families.husky import HuskyFamily
from services.scenes.families.random import RandomFamily
from services.scenes.families.shelf import ShelfFamily

__all__ = ["FAMILIES", "FamilyConfig", "PlacementError", "SceneFamily", "family_names", "get_family"]

FAMILIES: MappingProxyType[str, SceneFamily] = MappingProxyType(
    {f.name: f for f in (RandomFamily(), HuskyFamily(), ConveyorFamily(), ShelfFamily())}
)
"""Every registered family by name, in the order of ``schemas.FAMILIES``."""


def family_names() -> tuple[str, ...]:
    return tuple(FAMILIES)


def get_family(name: str) -> SceneFamily:
    """The family registered as ``name``; an unknown name is refused with the known ones."""
    try:
        return FAMILIES[name]
    except KeyError:
        raise UnknownNameError("scene family", name, FAMILIES) from None
