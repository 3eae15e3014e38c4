"""Ranking candidate sequences of a configuration by predicted makespan, with the scope's active model.

Loaded networks and their records are cached per model version (a version's weights never change), and
the active version of a scope is cached until the index's change stamp moves (any commit), so a request
asks the store only whether anything changed, and only the first request after a model swap pays the load;
every candidate of a request goes through one batched forward pass, of the model's frozen graph
(:mod:`services.learning.inference`).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import torch

from retamp.errors import InvalidInputError
from schemas import SceneConfig, Sequence
from schemas.records import ModelRecord
from services.dataset.store import DatasetStore
from services.learning import registry
from services.learning.candidates import check_covers, held_objects, sample_candidates, sequence_space
from services.learning.errors import StaleFeaturesError
from services.learning.features import check_fits, encode, kind_of_width
from services.learning.inference import FrozenModel
from services.learning.joint_replay import WAIT_REVISION
from services.learning.model import MakespanModel
from services.learning.scopes import UNIFIED, check_scope, is_unified
from services.learning.targets import unscale
from services.planning.sequences import pending_objects

CACHED_MODELS = 4
CACHED_RECORDS = 256
DEFAULT_CANDIDATES = 100


@dataclass(frozen=True)
class RankedSequence:
    sequence: Sequence
    predicted_makespan: float
    """Predicted makespan in time steps (eq. 3.6)."""


@dataclass(frozen=True)
class Ranking:
    model_version: str
    scope: str
    configuration_id: str
    ranked: list[RankedSequence]
    enumerated: bool
    """True when the candidates were drawn from the configuration's sequence space, not given."""
    space_size: int | None = None


def resolve_scope(scene: SceneConfig, scope: str | None) -> str:
    """The scope to rank with: the configuration's family by default; a family scope must match it."""
    if scope is None:
        return scene.family
    check_scope(scope)
    if scope not in (UNIFIED, scene.family):
        raise InvalidInputError(
            f"scope {scope!r} does not fit a {scene.family!r} configuration; use {scene.family!r} or {UNIFIED!r}"
        )
    return scope


class Ranker:
    """Ranks with the models of one store; safe to share between threads."""

    def __init__(self, store: DatasetStore, threads: int | None = None) -> None:
        self.store = store
        self.threads = threads if threads is not None else store.settings.rank_threads
        self._nets: OrderedDict[str, FrozenModel] = OrderedDict()
        self._records: dict[str, ModelRecord] = {}
        self._active: dict[str, tuple[int, str]] = {}
        self._lock = threading.Lock()

    def active_version(self, scope: str) -> str:
        """The active model version of ``scope``, as of the last commit to the index.

        The stamp is read before the query, so a commit between the two can only make the cached entry
        look older than it is (the next request asks again), never newer.
        """
        stamp = self.store.index.change_stamp()
        if stamp is not None:
            with self._lock:
                cached = self._active.get(scope)
            if cached is not None and cached[0] == stamp:
                return cached[1]
        version = registry.active_version(self.store, scope)
        if stamp is not None:
            with self._lock:
                self._active[scope] = (stamp, version)
        return version

    def record(self, version: str) -> ModelRecord:
        """The registered model ``version`` (its scope, architecture and weights never change once stored)."""
        with self._lock:
            if version in self._records:
                return self._records[version]
        record = registry.get(self.store, version)
        with self._lock:
            if len(self._records) >= CACHED_RECORDS:
                self._records.clear()
            self._records[version] = record
        return record

    def net(self, record: ModelRecord) -> MakespanModel:
        """The loaded model of ``record`` (as trained: the eager network)."""
        return self.frozen(record).net

    def frozen(self, record: ModelRecord) -> FrozenModel:
        """The loaded model of ``record`` with its frozen graphs, which rank."""
        with self._lock:
            if record.version in self._nets:
                self._nets.move_to_end(record.version)
                return self._nets[record.version]
        frozen = FrozenModel(registry.load(self.store, record))
        with self._lock:
            frozen = self._nets.setdefault(record.version, frozen)
            while len(self._nets) > CACHED_MODELS:
                self._nets.popitem(last=False)
        return frozen

    def predict(
        self, record: ModelRecord, scene: SceneConfig, sequences: list[Sequence], checked: bool = False
    ) -> np.ndarray:
        """Predicted makespans (steps) of ``sequences`` in one forward pass (``checked``: they are known to fit)."""
        net = self.frozen(record)
        unified = is_unified(record.scope)
        with_derived, joint, waits = kind_of_width(net.arch.n_features, unified)
        if waits and net.arch.wait_revision != WAIT_REVISION:
            raise StaleFeaturesError(
                f"model {record.version} was trained on revision {net.arch.wait_revision} of the waiting replay's "
                f"columns, which this version computes as revision {WAIT_REVISION}; train a new one with "
                f"`retamp train --scope {record.scope} --joint-replay --waiting-replay`"
            )
        features = encode(scene, sequences, unified, with_derived, checked=checked, joint=joint, waits=waits)
        if torch.get_num_threads() != self.threads:
            torch.set_num_threads(self.threads)
        with torch.inference_mode():
            y = net(torch.from_numpy(features.x), torch.from_numpy(features.padding))
            Y = unscale(y, net.y_max)
        out: np.ndarray = Y.numpy().astype(np.float64)
        return out

    def rank(
        self,
        scene: SceneConfig,
        sequences: list[Sequence] | None = None,
        scope: str | None = None,
        candidates: int = DEFAULT_CANDIDATES,
        version: str | None = None,
        seed: int = 0,
    ) -> Ranking:
        """``sequences`` (or up to ``candidates`` drawn from the configuration) ordered by predicted makespan.

        ``version`` picks a registered model; by default the scope's active one.
        """
        scope = resolve_scope(scene, scope)
        record = self.record(version if version is not None else self.active_version(scope))
        if version is not None and record.scope != scope:
            raise InvalidInputError(f"model {version} has scope {record.scope!r}, not {scope!r}")
        enumerated = sequences is None
        space_size = None
        if sequences is None:
            space = sequence_space(scene)
            space_size = space.count()
            sequences = sample_candidates(space, candidates, seed)
        elif not sequences:
            raise InvalidInputError("sequences is empty; give at least one, or leave it out to rank drawn candidates")
        pending, holders = set(pending_objects(scene)), held_objects(scene)
        robots, objects = {r.id for r in scene.robots}, {o.id for o in scene.objects}
        for i, seq in enumerate(sequences):
            try:
                check_fits(scene, seq, robots, objects)
                check_covers(scene, seq, pending, holders)
            except InvalidInputError as exc:
                raise InvalidInputError(f"sequence {i} does not fit the configuration: {exc}") from None
        predicted = self.predict(record, scene, sequences, checked=True)
        order = np.argsort(predicted, kind="stable")
        ranked = [RankedSequence(sequences[i], float(predicted[i])) for i in order]
        return Ranking(record.version, scope, scene.content_hash(), ranked, enumerated, space_size)
