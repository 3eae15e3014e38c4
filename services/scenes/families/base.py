"""What every scene family is: a name, a frozen config of sampling parameters, and a sampler.

A family's :meth:`SceneFamily.sample` draws one *raw* scene from a ``numpy`` generator; it aims for
feasibility with cheap geometric rules (reach annuli, footprints that do not overlap) but does not run
the MuJoCo check. :func:`services.scenes.sampling.sample` checks and resamples.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from retamp.errors import InvalidInputError, SamplingError, UnknownNameError
from schemas import END_EFFECTORS, SceneConfig
from schemas.geometry import MAX_BOX_SIZE, MIN_BOX_SIZE
from schemas.scene import EndEffector


class PlacementError(SamplingError):
    """A raw sample could not place its robots or boxes within its own rejection budget."""


Range = tuple[int, int]


@dataclass(frozen=True)
class FamilyConfig:
    """Sampling parameters shared by every family; lengths in metres.

    ``robots`` and ``objects`` are inclusive count ranges; each box side is drawn from ``box_size``.
    """

    robots: Range = (1, 1)
    objects: Range = (1, 1)
    box_size: tuple[float, float] = (0.04, 0.12)
    end_effector: EndEffector = "vacuum"
    clearance: float = 0.03
    """Smallest gap between the footprints (bounding circles) of two boxes' starts or goals."""
    placement_tries: int = 200
    """Rejection tries per box pose inside one raw sample."""

    def __post_init__(self) -> None:
        self._coerce_types()
        for what in ("robots", "objects"):
            lo, hi = getattr(self, what)
            if not 1 <= lo <= hi:
                raise InvalidInputError(f"{what} range must satisfy 1 <= lo <= hi, got ({lo}, {hi})")
        lo_s, hi_s = self.box_size
        if not MIN_BOX_SIZE <= lo_s <= hi_s <= MAX_BOX_SIZE:
            raise InvalidInputError(
                f"box_size must satisfy {MIN_BOX_SIZE} <= lo <= hi <= {MAX_BOX_SIZE} m, got ({lo_s}, {hi_s})"
            )
        if self.end_effector not in END_EFFECTORS:
            raise UnknownNameError("end effector", self.end_effector, END_EFFECTORS)
        if self.clearance < 0 or self.placement_tries < 1:
            raise InvalidInputError("clearance must be >= 0 and placement_tries >= 1")

    def _coerce_types(self) -> None:
        """Refuse values whose type differs from the field's default (lists become tuples).

        Overrides come from the CLI and JSON, so a misspelt or mistyped value fails here, by name.
        """
        for f in dataclasses.fields(self):
            value, default = getattr(self, f.name), f.default
            if isinstance(default, tuple):
                if not isinstance(value, tuple | list) or len(value) != len(default):
                    raise InvalidInputError(f"{f.name} must be a sequence of {len(default)} values, got {value!r}")
                if not all(_same_kind(v, d) for v, d in zip(value, default, strict=True)):
                    raise InvalidInputError(f"{f.name} must hold numbers like {default!r}, got {value!r}")
                object.__setattr__(self, f.name, tuple(value))
            elif not _same_kind(value, default):
                raise InvalidInputError(f"{f.name} must be a {type(default).__name__} like {default!r}, got {value!r}")

    def replace(self, **changes: Any) -> FamilyConfig:
        """A copy with ``changes`` applied; an unknown field name is refused with the known ones."""
        known = {f.name for f in dataclasses.fields(self)}
        for name in changes:
            if name not in known:
                raise UnknownNameError(f"{type(self).__name__} parameter", name, known)
        return dataclasses.replace(self, **changes)


def _same_kind(value: Any, default: Any) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, int | float) and not isinstance(value, bool)
    return isinstance(value, type(default))


class SceneFamily(ABC):
    """A registered scene family. Subclasses set the class attributes and implement the two methods."""

    name: ClassVar[str]
    robot_limits: ClassVar[Range]
    """Inclusive range of robot counts the family's layout supports (overrides are checked against it)."""
    object_limits: ClassVar[Range]

    @abstractmethod
    def default_config(self) -> FamilyConfig:
        """The family's default sampling parameters."""

    @abstractmethod
    def sample(self, rng: np.random.Generator, config: FamilyConfig) -> SceneConfig:
        """One raw scene (no seed set); raises :class:`PlacementError` when it cannot place everything."""

    def __repr__(self) -> str:
        return f"<scene family {self.name!r}>"
