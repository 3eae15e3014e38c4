"""Threaded batches give the flags of one thread, and follow edits of the world after ``sync``."""

from __future__ import annotations

import numpy as np

from services.collision.batch import MIN_STATES_PER_THREAD, BatchChecker
from services.collision.kernels import check_batch
from services.collision.validation import sample_states
from services.collision.world import build_world
from services.scenes.builder import build
from services.scenes.sampling import sample


def test_threads_agree_with_one_thread_and_follow_synced_edits() -> None:
    scene = sample("conveyor", 0, robots=4, objects=3)
    world, _ = build_world(scene, build(scene, visual=False))
    qs = sample_states(scene, 3 * MIN_STATES_PER_THREAD, np.random.default_rng(0), near_home=0.3)
    with BatchChecker(world, threads=3) as batch:
        flags = batch.check(qs)
        assert np.array_equal(flags, check_batch(world, qs))
        assert 0 < flags.sum() < len(flags)
        world.box_on[:] = False  # no static boxes: fewer collisions, on every thread once synced
        batch.sync()
        fewer = batch.check(qs)
        assert np.array_equal(fewer, check_batch(world, qs))
        assert fewer.sum() < flags.sum()
