"""The admin dashboard: renders on an empty and a filled index, shows jobs, families and models, escapes
what it shows; the makespan histograms come as PNG, drawn once per plan count."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

import api.plots
from schemas.records import ModelRecord
from services.dataset import jobs
from services.dataset.store import DatasetStore
from tests.api.conftest import AUTH, TINY_JOB, scene_id

PNG = b"\x89PNG\r\n\x1a\n"


def _store(client: TestClient) -> DatasetStore:
    store: DatasetStore = client.app.state.store  # type: ignore[attr-defined]
    return store


def test_root_redirects_to_the_dashboard_of_an_empty_index(client: TestClient) -> None:
    r = client.get("/", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/dashboard"
    page = client.get("/dashboard")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert "no jobs yet" in page.text and "no plans yet" in page.text and "no models registered" in page.text
    assert 'href="/docs"' in page.text and "<img" not in page.text and "<script" not in page.text
    assert "http://" not in page.text and "https://" not in page.text  # nothing fetched from elsewhere
    missing = client.get("/stats/plots/makespan_random.png")
    assert missing.status_code == 404 and "none yet" in missing.json()["detail"]


def test_the_dashboard_shows_jobs_families_and_plots_of_a_filled_index(
    eager_client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    job = eager_client.post("/jobs", json={"scene_id": scene_id(eager_client), **TINY_JOB}, headers=AUTH).json()
    queued = eager_client.post("/jobs", json={"family": "random", "robots": 1, "objects": 1, **TINY_JOB, "seed": 9},
                               headers=AUTH)
    assert queued.status_code == 202
    page = eager_client.get("/dashboard").text
    assert job["id"][:16] in page and '<span class="state done">done</span>' in page
    assert '<progress value="2" max="2"></progress> 100 %' in page
    assert "<td>random</td>" in page and 'src="/stats/plots/makespan_random.png"' in page
    counts = jobs.count_by_state(_store(eager_client).index)
    assert counts["done"] == 2 and sum(counts.values()) == 2

    drawn: list[int] = []
    render = api.plots.render

    def counted(data: dict[str, dict[str, list[int]]]) -> dict[str, bytes]:
        drawn.append(1)
        return render(data)

    monkeypatch.setattr(api.plots, "render", counted)
    for name in ("makespan_random", "makespan_families", "makespan_random"):
        r = eager_client.get(f"/stats/plots/{name}.png")
        assert r.status_code == 200 and r.headers["content-type"] == "image/png" and r.content.startswith(PNG)
    assert drawn == [1]  # drawn once for this plan count
    unknown = eager_client.get("/stats/plots/makespan_kitchen.png")
    assert unknown.status_code == 404 and "makespan_families, makespan_random" in unknown.json()["detail"]
    assert eager_client.get("/stats/plots/..%2Fsecret.png").status_code in (404, 422)


def test_every_value_on_the_page_is_escaped(client: TestClient) -> None:
    job = client.post("/jobs", json={"scene_id": scene_id(client), **TINY_JOB}, headers=AUTH).json()
    hostile = "<script>alert('x')</script> & \"quoted\" <img src=x onerror=alert(1)>"
    jobs.fail_job(_store(client).index, job["id"], f"plan: {hostile}")
    model = ModelRecord(version="v1", scope="random", metrics=json.dumps({"note": hostile, "val_mse": 0.01}),
                        weights_sha256="0" * 64, plans_seen=3)
    store = _store(client)
    with store.index.transaction() as conn:
        store.index.insert_ignore(conn, [model])
    page = client.get("/dashboard").text
    assert "<script" not in page and "<img src=x" not in page and "onerror=alert(1)>" not in page
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; &quot;quoted&quot;" in page
    assert '<span class="state failed">failed</span>' in page and "<code>v1</code>" in page
