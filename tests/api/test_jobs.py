"""Jobs through the API: submitted once however often they are posted, run by the worker's task code
(eagerly here), followed, listed, cancelled; the dataset read back with its trajectories."""

from __future__ import annotations

import io

import pyarrow as pa
import pyarrow.parquet as pq
from fastapi.testclient import TestClient

from retamp.settings import Settings
from tests.api.conftest import AUTH, TINY_JOB, TINY_SCENE, Recorder, scene_id
from workers.app import create_celery
from workers.dispatch import submit


def test_a_scene_posted_twice_is_one_configuration(client: TestClient) -> None:
    first = client.post("/scenes", json=TINY_SCENE, headers=AUTH)
    again = client.post("/scenes", json=TINY_SCENE, headers=AUTH)
    assert (first.status_code, again.status_code) == (201, 200)
    assert first.json()["id"] == again.json()["id"] == first.json()["scene_id"]
    stored = client.get(f"/scenes/{first.json()['id']}").json()
    assert stored["family"] == "random" and stored["n_robots"] == 1
    assert client.get("/stats").json()["configurations"] == 1


def test_a_job_posted_twice_is_one_job_enqueued_while_queued(client: TestClient, recorder: Recorder) -> None:
    body = {"scene_id": scene_id(client), **TINY_JOB}
    first = client.post("/jobs", json=body, headers=AUTH)
    again = client.post("/jobs", json=body, headers=AUTH)
    assert first.status_code == again.status_code == 202
    job = first.json()
    assert job["id"] == again.json()["id"] and job["state"] == "queued" and job["total"] == 2
    assert first.headers["location"] == f"/jobs/{job['id']}"
    assert recorder.sent == [("retamp.start_job", (job["id"],))] * 2
    listed = client.get("/jobs").json()
    assert [j["id"] for j in listed["items"]] == [job["id"]]
    other = client.post("/jobs", json={**body, "seed": 2}, headers=AUTH).json()
    assert other["id"] != job["id"]
    assert [j["id"] for j in client.get("/jobs", params={"limit": 1, "offset": 1}).json()["items"]] == [job["id"]]


def test_cancel_a_queued_job_and_its_pending_units_do_nothing(client: TestClient, settings: Settings) -> None:
    sid = scene_id(client)
    job = client.post("/jobs", json={"scene_id": sid, **TINY_JOB}, headers=AUTH).json()
    cancelled = client.post(f"/jobs/{job['id']}/cancel", headers=AUTH)
    assert cancelled.status_code == 200 and cancelled.json()["state"] == "cancelled"
    assert client.post(f"/jobs/{job['id']}/cancel", headers=AUTH).json()["state"] == "cancelled"
    celery = create_celery(settings, eager=True)
    submit(celery, "retamp.start_job", job["id"])  # the messages still in the queue
    submit(celery, "retamp.plan_unit", job["id"], sid, 0)
    celery.close_store()
    assert client.get("/plans").json()["total"] == 0
    assert client.get(f"/jobs/{job['id']}").json()["done"] == 0
    assert client.post("/jobs", json={"scene_id": sid, **TINY_JOB}, headers=AUTH).json()["state"] == "cancelled"


def test_a_tiny_job_runs_to_done_and_its_plans_and_trajectories_read_back(eager_client: TestClient) -> None:
    body = {"scene_id": scene_id(eager_client), **TINY_JOB}
    eager_client.post("/jobs", json=body, headers=AUTH)
    job = eager_client.post("/jobs", json=body, headers=AUTH).json()  # posted again once it has run
    assert job["state"] == "done" and job["done"] == job["total"] == 2, job
    plans = eager_client.get("/plans", params={"status": "success"}).json()
    assert plans["total"] >= 1 and plans["total"] == len(plans["items"])
    assert eager_client.get("/plans").json()["total"] == eager_client.get("/stats").json()["plans"]
    plan = plans["items"][0]
    assert eager_client.get(f"/plans/{plan['plan_id']}").json() == plan
    steps = plan["makespan"] + 1
    doc = eager_client.get(f"/plans/{plan['plan_id']}/trajectory", params={"format": "json"}).json()
    assert len(doc["rows"]) == steps and doc["robot_ids"] == ["r0"]
    parquet = eager_client.get(f"/plans/{plan['plan_id']}/trajectory")
    assert parquet.headers["content-type"] == "application/vnd.apache.parquet"
    assert pq.read_table(io.BytesIO(parquet.content)).num_rows == steps
    arrow = eager_client.get(f"/plans/{plan['plan_id']}/trajectory", params={"format": "arrow"})
    assert pa.ipc.open_stream(arrow.content).read_all().column("step").to_pylist() == list(range(steps))
    finished = eager_client.post(f"/jobs/{job['id']}/cancel", headers=AUTH)
    assert finished.status_code == 409 and "done" in finished.json()["detail"]
