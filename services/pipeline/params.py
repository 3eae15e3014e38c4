"""What a generate job does, and how many units of work it has at most."""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, fields
from typing import Any

from retamp.errors import InvalidInputError
from schemas import FAMILIES
from schemas.records import HEX64, sha256_hex
from services.planning.registry import DEFAULT_PLANNER

JOB_KIND = "generate"


@dataclass(frozen=True)
class GenerateParams:
    """A generate job; every random choice derives from ``seed``.

    ``roots`` names stored configurations to start from (``configs`` is then their number); without
    roots the job samples ``configs`` configurations of ``family``.
    """

    family: str
    configs: int = 1
    drops: int = 1
    plans: int = 10
    depth: int = 1
    seed: int = 0
    budget_s: float = 10.0
    """Compute budget of each sequence search (one configuration)."""
    planner: str = DEFAULT_PLANNER
    robots: int | None = None
    objects: int | None = None
    roots: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "budget_s", float(self.budget_s))  # 2 and 2.0 are one job
        if self.family not in FAMILIES:
            raise InvalidInputError(f"unknown family {self.family!r}; known: {', '.join(FAMILIES)}")
        limits = {"configs": (1, 100_000), "drops": (0, 1000), "plans": (1, 1000), "depth": (0, 5)}
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise InvalidInputError(f"{name} is {value}; allowed range is [{lo}, {hi}]")
        if not 0 <= self.seed < 2**63:
            raise InvalidInputError(f"seed is {self.seed}; allowed range is [0, 2**63)")
        if not 0.0 < self.budget_s <= 3600.0:
            raise InvalidInputError(f"budget_s is {self.budget_s}; allowed range is (0, 3600] s")
        if self.roots and len(self.roots) != self.configs:
            raise InvalidInputError(f"configs is {self.configs} but {len(self.roots)} root configurations are given")
        for root in self.roots:
            if not re.fullmatch(HEX64, root):
                raise InvalidInputError(f"root configuration id {root!r} is not 64 lowercase hex digits")

    def unit_seed(self, *path: object) -> int:
        """A seed for one unit of work, from the job seed and the unit's place in the job."""
        return int(sha256_hex("unit", self.seed, *path)[:15], 16)

    def to_json(self) -> dict[str, Any]:
        """The parameters as a JSON object (what a job row stores and its id is hashed from)."""
        out = asdict(self)
        out["roots"] = list(self.roots)
        return out

    @classmethod
    def from_json(cls, value: dict[str, Any]) -> GenerateParams:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(value) - known)
        if unknown:
            raise InvalidInputError(f"unknown job parameters {unknown}; allowed: {', '.join(sorted(known))}")
        args = dict(value)
        if "roots" in args:
            args["roots"] = tuple(args["roots"])
        return cls(**args)


def subtree_units(params: GenerateParams, level: int) -> int:
    """Units of the tree below (and including) one configuration at ``level`` of a job."""
    return sum(params.drops**d for d in range(params.depth - level + 1))


def planned_units(params: GenerateParams) -> int:
    """How many configurations a job plans at most (originals and every g¹ of every level)."""
    return params.configs * subtree_units(params, 0)
