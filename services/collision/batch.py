"""Batched checks of many full states on several threads.

:func:`~services.collision.kernels.check_batch` runs without the GIL, so threads that each own a copy
of the world (its scratch buffers are per call site, not per state) check disjoint slices of a batch in
parallel. A planner's own queries stay single-threaded: their batches are a motion's few dozen states.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from services.collision.kernels import check_batch
from services.collision.world import World

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

MIN_STATES_PER_THREAD = 2048
"""Below this many states per thread the hand-off costs more than the thread saves."""


def default_threads() -> int:
    """The CPUs this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


class BatchChecker:
    """Checks ``(n, R, 6)`` state batches of one world on ``threads`` threads (:func:`check_batch` per slice).

    The world is copied once per extra thread; edit the world only between calls and through
    :meth:`sync`, which copies its arrays into the threads' copies.
    """

    def __init__(self, world: World, threads: int | None = None) -> None:
        self.threads = max(1, threads if threads is not None else default_threads())
        self.worlds = [world] + [_copy(world) for _ in range(self.threads - 1)]
        self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="collision") if self.threads > 1 else None

    def sync(self) -> None:
        """Copy the first world's current arrays into the other threads' worlds (its scalar fields cannot
        change: a world is a tuple)."""
        for world in self.worlds[1:]:
            for dst, src in zip(world, self.worlds[0], strict=True):
                if isinstance(src, np.ndarray):
                    np.copyto(cast(np.ndarray, dst), src)

    def check(self, qs: Array, t: float = 0.0) -> BoolArray:
        """``(n,)`` collision flags, as :func:`check_batch` of the whole batch would give."""
        n = qs.shape[0]
        parts = min(self.threads, max(1, n // MIN_STATES_PER_THREAD))
        if self._pool is None or parts == 1:
            return check_batch(self.worlds[0], qs, t)
        bounds = np.linspace(0, n, parts + 1).astype(int)
        futures = [
            self._pool.submit(check_batch, self.worlds[i], qs[bounds[i] : bounds[i + 1]], t) for i in range(parts)
        ]
        return np.concatenate([f.result() for f in futures])

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self) -> BatchChecker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _copy(world: World) -> World:
    fields: list[Any] = [a.copy() if isinstance(a, np.ndarray) else a for a in world]
    return World(*fields)
