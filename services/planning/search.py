"""Anytime sequence search: random search, and greedy descent with random restarts (Hartmann & Toussaint).

Both yield one ``PlanSummary`` per attempt as soon as it is made — successes with their makespan, failures
and pruned sequences with their reason — each carrying the cumulative compute time since the search
began, which is what the Makespan–Time curves plot.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from retamp.errors import UnknownNameError
from schemas import Sequence
from schemas.plan import PlanSummary
from services.planning.sequences import SequenceSpace

SearchMethod = Literal["random", "greedy"]
SEARCH_METHODS: tuple[str, ...] = ("random", "greedy")


@dataclass(frozen=True)
class Outcome:
    """What planning one sequence gave."""

    valid: bool
    makespan: int | None
    reason: str | None = None
    aborted: bool = False


class SequencePlanner(Protocol):
    """Plans whole sequences; implementations reuse the plan of a common prefix where they can."""

    def plan(self, sequence: Sequence, deadline: float | None = None) -> Outcome:
        """Plan ``sequence``; give up (``aborted``) once ``time.perf_counter()`` passes ``deadline``."""
        ...

    def lower_bound(self, sequence: Sequence) -> float: ...


@dataclass
class _Clock:
    budget_s: float
    started: float = 0.0

    def __post_init__(self) -> None:
        self.started = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def left(self) -> bool:
        return self.elapsed() < self.budget_s

    def deadline(self) -> float | None:
        return None if self.budget_s == float("inf") else self.started + self.budget_s


class _Evaluator:
    """Plans sequences once each, remembering results, and turns them into summaries."""

    def __init__(self, planner: SequencePlanner, clock: _Clock) -> None:
        self.planner = planner
        self.clock = clock
        self.results: dict[Sequence, Outcome] = {}
        self.best: int | None = None
        self.successes = 0

    def seen(self, seq: Sequence) -> bool:
        return seq in self.results

    def evaluate(self, seq: Sequence) -> PlanSummary:
        t0 = time.perf_counter()
        bound = self.planner.lower_bound(seq)
        if self.best is not None and bound >= self.best:
            outcome = Outcome(False, None, f"pruned: lower bound {bound:.1f} >= best makespan {self.best}")
            status = "aborted"
        else:
            outcome = self.planner.plan(seq, self.clock.deadline())
            status = "success" if outcome.valid else "aborted" if outcome.aborted else "failed"
        self.results[seq] = outcome
        if outcome.valid and outcome.makespan is not None:
            self.successes += 1
            self.best = outcome.makespan if self.best is None else min(self.best, outcome.makespan)
        return PlanSummary(
            sequence=seq,
            status=status,  # type: ignore[arg-type]
            valid=outcome.valid,
            makespan=outcome.makespan,
            compute_s=time.perf_counter() - t0,
            cumulative_s=self.clock.elapsed(),
            failure_reason=outcome.reason,
            lower_bound=bound,
        )


def search(
    space: SequenceSpace,
    planner: SequencePlanner,
    method: str = "greedy",
    budget_s: float = 10.0,
    max_plans: int = 100,
    seed: int = 0,
) -> Iterator[PlanSummary]:
    """Search sequences until the budget is spent, ``max_plans`` plans succeeded or every sequence was tried."""
    if method not in SEARCH_METHODS:
        raise UnknownNameError("search method", method, SEARCH_METHODS)
    rng = np.random.default_rng(seed)
    clock = _Clock(budget_s)
    ev = _Evaluator(planner, clock)
    total = space.count()
    draw = _random_unseen(space, ev, rng, total)

    def more() -> bool:
        return clock.left() and ev.successes < max_plans and len(ev.results) < total

    if method == "random":
        while more():
            seq = draw()
            if seq is None:
                return
            yield ev.evaluate(seq)
        return

    while more():
        current = draw()
        if current is None:
            return
        summary = ev.evaluate(current)
        yield summary
        current_makespan = summary.makespan if summary.valid else None
        improved = True
        while improved and more():
            improved = False
            neighbours = space.neighbours(current)
            for i in rng.permutation(len(neighbours)):
                if not more():
                    return
                cand = neighbours[int(i)]
                if ev.seen(cand):
                    continue
                summary = ev.evaluate(cand)
                yield summary
                if summary.valid and summary.makespan is not None and (
                    current_makespan is None or summary.makespan < current_makespan
                ):
                    current, current_makespan, improved = cand, summary.makespan, True
                    break


def _random_unseen(
    space: SequenceSpace, ev: _Evaluator, rng: np.random.Generator, total: int
) -> Callable[[], Sequence | None]:
    """A function drawing a random sequence not tried yet (``None`` once all have been tried)."""
    enumerated: list[Sequence] | None = None

    def draw() -> Sequence | None:
        nonlocal enumerated
        for _ in range(64):
            seq = space.random(rng)
            if not ev.seen(seq):
                return seq
        if enumerated is None:
            enumerated = list(space.enumerate()) if total <= 100_000 else []
        rest = [s for s in enumerated if not ev.seen(s)]
        return rest[int(rng.integers(len(rest)))] if rest else None

    return draw


def plan_one(planner: SequencePlanner, sequence: Sequence) -> PlanSummary:
    """Plan a single given sequence and summarise it like a search attempt."""
    return _Evaluator(planner, _Clock(float("inf"))).evaluate(sequence)
