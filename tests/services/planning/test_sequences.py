"""The sequence space and the anytime search, on a planner whose makespans are known."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from retamp.errors import InvalidInputError, UnknownNameError
from schemas import Bounds, ObjectConfig, Pose, RobotConfig, SceneConfig, Sequence
from services.planning.search import Outcome, search
from services.planning.sequences import Reach, SequenceSpace, first_difference, pending_objects


def _scene(n_robots: int = 2, n_objects: int = 3) -> SceneConfig:
    return SceneConfig(
        family="random",
        robots=[RobotConfig(id=f"r{i}", base=Pose(pos=(i * 1.0, 0.0, 0.0))) for i in range(n_robots)],
        objects=[
            ObjectConfig(
                id=f"b{j}",
                size=(0.05, 0.05, 0.05),
                start=Pose(pos=(0.5, 0.1 * j, 0.025)),
                goal=Pose(pos=(0.5, -0.1 * j - 0.2, 0.025)),
            )
            for j in range(n_objects)
        ],
        workspace=Bounds(lo=(-1, -1, 0), hi=(2, 1, 1)),
    )


def _reach_all(scene: SceneConfig) -> dict[str, Reach]:
    ids = frozenset(r.id for r in scene.robots)
    return {o.id: Reach(start=ids, goal=ids) for o in scene.objects}


def test_count_matches_enumeration_and_every_sequence_is_valid() -> None:
    scene = _scene(2, 3)
    space = SequenceSpace(scene, _reach_all(scene))
    # per object: 2 picks + 2 ordered handovers; 3! orders
    assert space.count() == 6 * 4**3
    seqs = list(space.enumerate())
    assert len(seqs) == len(set(seqs)) == space.count()
    for s in seqs[:50]:
        s.check_fits(scene)


def test_handover_needs_two_robots_and_unreachable_objects_are_reported() -> None:
    scene = _scene(1, 1)
    space = SequenceSpace(scene, _reach_all(scene))
    assert [t.type for t in space.options["b0"]] == ["pick"]
    reach = {"b0": Reach(start=frozenset({"r0"}), goal=frozenset())}
    with pytest.raises(InvalidInputError, match="object 'b0'"):
        SequenceSpace(scene, reach)


def test_object_at_its_goal_needs_no_task() -> None:
    scene = _scene(1, 2)
    done = scene.objects[1].model_copy(update={"start": scene.objects[1].goal})
    scene = scene.model_copy(update={"objects": [scene.objects[0], done]})
    assert pending_objects(scene) == ["b0"]


def test_scene_with_every_object_at_its_goal_is_refused_with_a_reason() -> None:
    scene = _scene(1, 1)
    done = scene.objects[0].model_copy(update={"start": scene.objects[0].goal})
    scene = scene.model_copy(update={"objects": [done]})
    with pytest.raises(InvalidInputError, match="already at its goal"):
        SequenceSpace(scene, _reach_all(scene))


def test_neighbours_reassign_swap_and_switch() -> None:
    scene = _scene(2, 2)
    space = SequenceSpace(scene, _reach_all(scene))
    seq = space.random(np.random.default_rng(0))
    neigh = space.neighbours(seq)
    assert seq not in neigh
    assert all(first_difference(seq, n) < len(seq.tasks) for n in neigh)
    assert len(neigh) == 2 * 3 + 1


class _KnownPlanner:
    """Makespan = 10 × position-weighted robot index sum; r1 picking b0 always fails."""

    def __init__(self) -> None:
        self.calls = 0

    def _cost(self, seq: Sequence) -> int:
        weights = [3 if t.type == "handover" else int(t.robots[0][1]) + 1 for t in seq.tasks]
        return 50 + sum((i + 1) * w for i, w in enumerate(weights))

    def plan(self, sequence: Sequence, deadline: float | None = None) -> Outcome:
        self.calls += 1
        if any(t.object == "b0" and t.robots == ("r1",) for t in sequence.tasks):
            return Outcome(False, None, "no path")
        return Outcome(True, self._cost(sequence))

    def lower_bound(self, sequence: Sequence) -> float:
        if any(t.object == "b0" and t.robots == ("r1",) for t in sequence.tasks):
            return 0.0
        return self._cost(sequence) - 1.0


@pytest.mark.parametrize("method", ["random", "greedy"])
def test_search_is_anytime_deterministic_and_finds_the_optimum(method: str) -> None:
    scene = _scene(2, 2)
    space = SequenceSpace(scene, _reach_all(scene))
    runs = []
    for _ in range(2):
        planner = _KnownPlanner()
        runs.append(list(search(space, planner, method=method, budget_s=30, max_plans=1000, seed=3)))
    assert [s.sequence for s in runs[0]] == [s.sequence for s in runs[1]]
    out = runs[0]
    assert all(b.cumulative_s >= a.cumulative_s for a, b in itertools.pairwise(out))
    best = min(s.makespan for s in out if s.valid and s.makespan is not None)
    truth = min(_KnownPlanner()._cost(s) for s in space.enumerate() if _KnownPlanner().plan(s).valid)
    assert best == truth
    failed = [s for s in out if s.status == "failed"]
    assert failed and all(s.failure_reason == "no path" for s in failed)


def test_greedy_prunes_by_lower_bound_and_respects_max_plans() -> None:
    scene = _scene(2, 3)
    space = SequenceSpace(scene, _reach_all(scene))
    out = list(search(space, _KnownPlanner(), method="greedy", budget_s=30, max_plans=5, seed=1))
    assert sum(s.valid for s in out) == 5
    big = list(search(space, _KnownPlanner(), method="greedy", budget_s=30, max_plans=10_000, seed=1))
    pruned = [s for s in big if s.status == "aborted"]
    assert pruned and all("pruned" in (s.failure_reason or "") for s in pruned)


def test_unknown_method_lists_the_known_ones() -> None:
    scene = _scene(1, 1)
    with pytest.raises(UnknownNameError, match="greedy, random"):
        list(search(SequenceSpace(scene, _reach_all(scene)), _KnownPlanner(), method="astar"))
