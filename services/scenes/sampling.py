"""``sample(family, seed, **overrides)``: a feasible scene of a family, deterministic in the seed.

One ``numpy.random.default_rng(seed)`` drives every draw; raw samples are checked with
:func:`services.scenes.feasibility.check` and redrawn from the same generator until one passes, so the
same seed and overrides always give the same scene (identical JSON).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from retamp.errors import InvalidInputError, SamplingError
from retamp.settings import get_settings
from schemas import SceneConfig
from services.scenes.families.base import FamilyConfig, PlacementError, Range, SceneFamily
from services.scenes.feasibility import check, pick_and_place_robots, reachable_robots
from services.scenes.registry import get_family

__all__ = ["configure", "sample"]

_COUNTS = {"robots": "robot_limits", "objects": "object_limits"}


def configure(family: SceneFamily, **overrides: Any) -> FamilyConfig:
    """The family's default config with ``overrides`` applied and checked.

    ``robots`` and ``objects`` take a count or an inclusive ``(lo, hi)`` range inside the family's
    limits; any other key must name a field of the family's config.
    """
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        changes[key] = _count_range(family, key, value) if key in _COUNTS else value
    return family.default_config().replace(**changes)


def _count_range(family: SceneFamily, key: str, value: Any) -> Range:
    lo_lim, hi_lim = getattr(family, _COUNTS[key])
    allowed = f"exactly {lo_lim}" if lo_lim == hi_lim else f"{lo_lim} to {hi_lim}"
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        lo = hi = int(value)
    elif isinstance(value, tuple | list) and len(value) == 2 and all(isinstance(v, int) for v in value):
        lo, hi = int(value[0]), int(value[1])
    else:
        raise InvalidInputError(f"{key} must be a count or a (lo, hi) range of counts, got {value!r}")
    if not lo_lim <= lo <= hi <= hi_lim:
        raise InvalidInputError(f"family {family.name!r} takes {allowed} {key}; got {value!r}")
    return (lo, hi)


def sample(family: str, seed: int, *, tries: int | None = None, **overrides: Any) -> SceneConfig:
    """A feasible scene of ``family`` drawn from ``seed``, carrying that seed.

    ``tries`` (default ``Settings.feasibility_tries``) bounds the raw samples drawn; when none passes
    the check, :class:`~retamp.errors.SamplingError` gives the last sample's reasons.
    """
    fam = get_family(family)
    config = configure(fam, **overrides)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**63:
        raise InvalidInputError(f"seed must be an integer in [0, 2**63), got {seed!r}")
    budget = get_settings().feasibility_tries if tries is None else tries
    if budget < 1:
        raise InvalidInputError(f"tries must be at least 1, got {budget}")
    rng = np.random.default_rng(int(seed))
    last: list[str] = []
    for _ in range(budget):
        try:
            scene = fam.sample(rng, config)
        except PlacementError as exc:
            last = [str(exc)]
            continue
        report = check(scene)
        if report.ok:
            lonely = _needs_handover(scene)
            if not lonely:
                return scene.model_copy(update={"seed": int(seed)})
            why = "no single robot can take it at its start and set it down at its goal"
            last = [f"object {oid!r}: {why}" for oid in lonely]
            continue
        last = report.reasons
    raise SamplingError(
        f"no feasible {family!r} scene for seed {seed} in {budget} tries; last reasons: " + "; ".join(last)
    )


def _needs_handover(scene: SceneConfig) -> list[str]:
    """Objects that no single robot can both pick at the start and place at the goal, by the planner's own
    criterion (:func:`services.scenes.feasibility.pick_and_place_robots`: the grasp must allow the place,
    and the approach poses must be free on the planner's sphere model too), and that reach both with the
    other robots at their start (:func:`services.scenes.feasibility.reachable_robots`).

    Sampled scenes avoid them: a handover in the air needs the second robot to set the box down holding
    it by a side face, which rarely fits near a floor or table, so such samples are mostly unsolvable.
    """
    from services.scenes.builder import build

    model = build(scene, visual=False)
    out = []
    for oid, robots in pick_and_place_robots(scene, model).items():
        # and with the other robots standing where they start, at the start and at the goal
        both = set(reachable_robots(scene, oid, "start", model)) & set(reachable_robots(scene, oid, "goal", model))
        if not set(robots) & both:
            out.append(oid)
    return out
