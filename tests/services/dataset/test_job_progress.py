"""Job progress in the index: each unit counts once, concurrent workers lose no count, the last unit ends
the job, and a cancelled or finished job keeps its state."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest

from services.dataset import DatasetStore, jobs


def test_a_unit_counts_once_and_the_last_one_ends_the_job(store: DatasetStore) -> None:
    job = store.create_job("generate", {"n": 1}, total=3)
    assert jobs.start_job(store.index, job.job_id).state == "running"
    assert jobs.complete_unit(store.index, job.job_id, "a", 2).done == 2
    assert jobs.complete_unit(store.index, job.job_id, "a", 2).done == 2  # the same unit again
    finished = jobs.complete_unit(store.index, job.job_id, "b")
    assert (finished.state, finished.done) == ("done", 3)
    assert [j.job_id for j in jobs.list_jobs(store.index)] == [job.job_id]  # unit markers are not listed
    with pytest.raises(jobs.JobStateError, match="is done"):
        jobs.cancel_job(store.index, job.job_id)


def test_concurrent_units_lose_no_count(store: DatasetStore) -> None:
    job = store.create_job("generate", {"n": 2}, total=40)
    jobs.start_job(store.index, job.job_id)
    with ThreadPoolExecutor(4) as pool:
        list(pool.map(lambda k: jobs.complete_unit(store.index, job.job_id, f"u{k}"), range(40)))
    final = store.get_job(job.job_id)
    assert (final.done, final.state) == (40, "done")


def test_a_cancelled_job_stays_cancelled(store: DatasetStore) -> None:
    job = store.create_job("generate", {"n": 3}, total=1)
    assert jobs.cancel_job(store.index, job.job_id).state == "cancelled"
    assert jobs.start_job(store.index, job.job_id).state == "cancelled"
    assert jobs.complete_unit(store.index, job.job_id, "a").state == "cancelled"
    assert jobs.fail_job(store.index, job.job_id, "boom").state == "cancelled"
