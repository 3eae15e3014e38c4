"""Training data from the dataset store: the successful plans of a scope, encoded, and their split.

A re-plan configuration is close kin of the configuration it was dropped from, so the 80/20 split is by
*root* configuration (an original and every configuration dropped from it, at any depth, fall on one
side): no configuration, and no drop of it, is in both the training and the test set. A dataset grown
from a single original (a demo) is split by configuration instead, and the split says so.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import select

from retamp.errors import InvalidInputError
from schemas import SceneConfig, Sequence
from schemas.records import ConfigurationRecord, PlanFilter, PlanRecord
from services.dataset.queries import MAX_PAGE
from services.dataset.store import DatasetStore
from services.dataset.tables import table_of
from services.learning.features import MAX_TASKS, SequenceFeatures, columns, concat, encode
from services.learning.scopes import families_of, is_unified

TEST_FRACTION = 0.2
IN_CHUNK = 500


@dataclass(frozen=True)
class TrainingData:
    """Encoded plans: features, makespans (steps), configuration index and root of each row."""

    features: SequenceFeatures
    makespans: NDArray[np.float32]
    groups: NDArray[np.int64]
    """Index of each row's configuration (rows of one configuration share it)."""
    roots: tuple[str, ...]
    """Root configuration id of each row."""
    configuration_ids: tuple[str, ...]
    families: dict[str, int] = field(default_factory=dict)
    """Successful plans per family."""
    scenes: tuple[SceneConfig, ...] = ()
    """The scene of each configuration (aligned with ``configuration_ids``; empty when not loaded)."""
    failures: SequenceFeatures | None = None
    """Sequences the planner failed on (failed or aborted) in configurations with a successful plan, when
    loaded: slower than any success of their configuration, by the pairwise objective's lights."""
    failure_groups: NDArray[np.int64] | None = None
    """Configuration index of each failure."""

    def __len__(self) -> int:
        return len(self.makespans)

    def subset(self, rows: NDArray[np.int64]) -> TrainingData:
        """The plans ``rows``, with the failures of their configurations."""
        fam: dict[str, int] = {}
        failures, failure_groups = self.failures, self.failure_groups
        if failures is not None and failure_groups is not None:
            kept = np.flatnonzero(np.isin(failure_groups, self.groups[rows]))
            failures = SequenceFeatures(failures.x[kept], failures.padding[kept])
            failure_groups = failure_groups[kept]
        return TrainingData(
            SequenceFeatures(self.features.x[rows], self.features.padding[rows]),
            self.makespans[rows],
            self.groups[rows],
            tuple(self.roots[i] for i in rows),
            self.configuration_ids,
            fam,
            self.scenes,
            failures,
            failure_groups,
        )


@dataclass(frozen=True)
class Split:
    train: TrainingData
    test: TrainingData
    train_roots: tuple[str, ...]
    test_roots: tuple[str, ...]
    by: str = "root configuration"
    """What the split keeps on one side: ``root configuration`` or ``configuration``."""


FAILED_STATUSES = ("failed", "aborted")
"""Statuses of a sequence the planner did not solve (``infeasible`` is a configuration's, not a sequence's)."""


def plans_of(store: DatasetStore, families: Iterable[str], status: str) -> list[PlanRecord]:
    """Every plan of ``families`` with ``status``, paged in the store's stable order."""
    plans: list[PlanRecord] = []
    for family in families:
        offset = 0
        while True:
            page = store.list_plans(PlanFilter(family=family, status=status), limit=MAX_PAGE, offset=offset)  # type: ignore[arg-type]
            plans += page
            if len(page) < MAX_PAGE:
                break
            offset += MAX_PAGE
    return plans


def successful_plans(store: DatasetStore, families: Iterable[str]) -> list[PlanRecord]:
    """Every successful plan of ``families``, paged in the store's stable order."""
    return [p for p in plans_of(store, families, "success") if p.makespan is not None]


def _configurations(store: DatasetStore, ids: Iterable[str]) -> dict[str, ConfigurationRecord]:
    table = table_of(ConfigurationRecord)
    wanted = sorted(set(ids))
    out: dict[str, ConfigurationRecord] = {}
    for i in range(0, len(wanted), IN_CHUNK):
        stmt = select(table).where(table.c.configuration_id.in_(wanted[i : i + IN_CHUNK]))
        out.update({c.configuration_id: c for c in store.index.fetch(ConfigurationRecord, stmt)})
    return out


def _roots(store: DatasetStore, configs: dict[str, ConfigurationRecord]) -> dict[str, str]:
    """The original configuration each configuration descends from."""
    parent_config: dict[str, str] = {}
    roots: dict[str, str] = {}

    def root(cid: str) -> str:
        seen = [cid]
        while True:
            config = configs.get(cid) or store.get_configuration(cid)
            configs[cid] = config
            if config.parent_plan_id is None:
                break
            if config.parent_plan_id not in parent_config:
                parent_config[config.parent_plan_id] = store.get_plan(config.parent_plan_id).configuration_id
            cid = parent_config[config.parent_plan_id]
            if cid in roots:
                cid = roots[cid]
                break
            seen.append(cid)
        for s in seen:
            roots[s] = cid
        return cid

    for cid in list(configs):
        root(cid)
    return roots


def load(
    store: DatasetStore, scope: str, with_derived: bool = True, with_failures: bool = False, joint: bool = False,
    waits: bool = False,
) -> TrainingData:
    """The successful plans of ``scope`` encoded for training (with the derived columns unless
    ``with_derived`` is False, the joint replay's when ``joint``, the waiting replay's when ``waits``; with
    the failures of their configurations when ``with_failures``)."""
    unified = is_unified(scope)
    plans = successful_plans(store, families_of(scope))
    if not plans:
        raise InvalidInputError(f"no successful plans for scope {scope!r} in the dataset; generate some first")
    configs = _configurations(store, (p.configuration_id for p in plans))
    roots = _roots(store, configs)
    by_config: dict[str, list[PlanRecord]] = {}
    for p in plans:
        by_config.setdefault(p.configuration_id, []).append(p)
    parts: list[SequenceFeatures] = []
    makespans: list[float] = []
    groups: list[int] = []
    row_roots: list[str] = []
    config_ids = tuple(sorted(by_config))
    families: dict[str, int] = {}
    scenes: list[SceneConfig] = []
    for g, cid in enumerate(config_ids):
        scene: SceneConfig = configs[cid].scene_config()
        scenes.append(scene)
        group = by_config[cid]
        sequences: list[Sequence] = [p.sequence_model() for p in group]
        parts.append(encode(scene, sequences, unified, with_derived, joint=joint, waits=waits))
        makespans += [float(p.makespan or 0) for p in group]
        groups += [g] * len(group)
        row_roots += [roots[cid]] * len(group)
        families[scene.family] = families.get(scene.family, 0) + len(group)
    failures, failure_groups = (
        _failures(store, scope, config_ids, scenes, with_derived, joint, waits) if with_failures else (None, None)
    )
    return TrainingData(
        concat(parts),
        np.asarray(makespans, dtype=np.float32),
        np.asarray(groups, dtype=np.int64),
        tuple(row_roots),
        config_ids,
        families,
        tuple(scenes),
        failures,
        failure_groups,
    )


def _failures(
    store: DatasetStore, scope: str, config_ids: tuple[str, ...], scenes: list[SceneConfig], with_derived: bool,
    joint: bool = False, waits: bool = False,
) -> tuple[SequenceFeatures, NDArray[np.int64]]:
    """The failed sequences of the configurations ``config_ids`` (ordered like them), encoded."""
    index = {cid: g for g, cid in enumerate(config_ids)}
    by_group: dict[int, list[Sequence]] = {}
    for status in FAILED_STATUSES:
        for p in plans_of(store, families_of(scope), status):
            g = index.get(p.configuration_id)
            if g is not None:
                by_group.setdefault(g, []).append(p.sequence_model())
    width = len(columns(is_unified(scope), with_derived, joint, waits))
    parts = [SequenceFeatures(np.zeros((0, MAX_TASKS, width), np.float32), np.zeros((0, MAX_TASKS), bool))]
    groups: list[int] = []
    for g in sorted(by_group):
        parts.append(encode(scenes[g], by_group[g], is_unified(scope), with_derived, joint=joint, waits=waits))
        groups += [g] * len(by_group[g])
    return concat(parts), np.asarray(groups, dtype=np.int64)


def split(data: TrainingData, seed: int, test_fraction: float = TEST_FRACTION) -> Split:
    """80/20 by root configuration (by configuration when there is one root), drawn from ``seed``."""
    by_root = len(set(data.roots)) >= 2
    keys = data.roots if by_root else tuple(data.configuration_ids[g] for g in data.groups)
    units = sorted(set(keys), key=lambda r: hashlib.sha256(f"{seed}:{r}".encode()).hexdigest())
    if len(units) < 2:
        raise InvalidInputError(
            f"the dataset holds successful plans of {len(units)} configuration(s); a train/test split needs at least 2"
        )
    n_test = min(len(units) - 1, max(1, round(len(units) * test_fraction)))
    test_units = set(units[:n_test])
    is_test = np.array([k in test_units for k in keys])
    train_roots = tuple(sorted({data.roots[i] for i in np.flatnonzero(~is_test)}))
    test_roots = tuple(sorted({data.roots[i] for i in np.flatnonzero(is_test)}))
    return Split(
        data.subset(np.flatnonzero(~is_test)),
        data.subset(np.flatnonzero(is_test)),
        train_roots,
        test_roots,
        "root configuration" if by_root else "configuration",
    )
