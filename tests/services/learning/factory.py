"""A synthetic store for the learning tests: tiny scenes and every sequence with a makespan from a fixed rule.

No planning: the makespans follow :func:`rule_makespan`, so a model can learn them and tests stay fast.
"""

from __future__ import annotations

import itertools

from schemas import Sequence, Task
from schemas.records import ConfigurationRecord, ModelRecord, PlanRecord
from services.dataset import PlanEntry
from services.dataset.store import DatasetStore
from tests.services.dataset import factory as f


def sequences(robots: tuple[str, ...], objects: tuple[str, ...]) -> list[Sequence]:
    """Every order of the objects with a pick by any robot or a handover by any ordered pair."""
    options = {
        o: [Task(type="pick", robots=(r,), object=o) for r in robots]
        + [Task(type="handover", robots=(a, b), object=o) for a in robots for b in robots if a != b]
        for o in objects
    }
    out = []
    for order in itertools.permutations(objects):
        for choice in itertools.product(*(options[o] for o in order)):
            out.append(Sequence(tasks=tuple(choice)))
    return out


def rule_makespan(seq: Sequence, shift: float) -> int:
    """Handovers are slow; the first task by r1 costs extra; the scene's shift adds a little."""
    m = 80.0 + 10.0 * len(seq.tasks) + 45.0 * sum(t.type == "handover" for t in seq.tasks)
    m += 20.0 if seq.tasks[0].robots[0] == "r1" else 0.0
    return int(round(m + 100.0 * shift))


def fill(store: DatasetStore, configs: int = 6, family: str = "conveyor") -> list[ConfigurationRecord]:
    """``configs`` two-robot two-box scenes with all 32 sequences planned by the rule."""
    records = []
    for i in range(configs):
        shift = 0.02 * i
        scene = f.scene(family=family, robots=2, objects=2, shift=shift)
        config = ConfigurationRecord.from_scene(scene)
        entries = [
            PlanEntry(
                PlanRecord.for_sequence(
                    config, seq, seed=0, code_version="test", status="success", planning_time_s=0.1,
                    makespan=rule_makespan(seq, shift),
                )
            )
            for seq in sequences(("r0", "r1"), ("b0", "b1"))
        ]
        store.write_unit([config], entries)
        records.append(config)
    return records


def stale_waiting_model(store: DatasetStore, scope: str = "conveyor") -> ModelRecord:
    """A registered model of the waiting replay's width, stamped with an older revision of its columns."""
    from services.learning import registry
    from services.learning.features import columns
    from services.learning.joint_replay import WAIT_REVISION
    from services.learning.model import Architecture, MakespanNet

    arch = Architecture(n_features=len(columns(False, True, True, True)), d_model=16, heads=2, feedforward=32,
                        head_hidden=8, wait_revision=WAIT_REVISION - 1)
    return registry.register(store, MakespanNet(arch), scope, objective="mse", metrics={}, data_summary={},
                             plans_seen=0)
