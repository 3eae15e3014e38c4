"""Every invalid request gets a 4xx whose body says what is wrong; none makes a 500."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from tests.api.conftest import AUTH, TINY_JOB
from tests.conftest import one_arm_scene

JSON = {**AUTH, "Content-Type": "application/json"}
HEX = "0" * 64


def _detail(r: object) -> str:
    body = r.json()  # type: ignore[attr-defined]
    assert isinstance(body["detail"], str) and body["detail"]
    return str(body["detail"])


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ("nonsense", "JSON decode error"),
        ("[1, 2]", "dictionary"),
        ('{"family": "husky", "seed": "one"}', "seed"),
        ('{"family": "kitchen", "seed": 1}', "'random', 'husky', 'conveyor' or 'shelf'"),
        ('{"family": "husky", "seed": -1}', "greater than or equal to 0"),
        ('{"family": "husky", "seed": 1, "colour": "red"}', "colour"),
        ('{"robots": [], "objects": []}', "robots"),
        ('{"seed": 1}', "family: Field required"),
        ('{"family": "husky", "seed": true}', "seed: Input should be a valid integer"),
        ('{"family": "husky", "seed": 1, "robots": 4}', "family 'husky' takes exactly 2 robots; got 4"),
    ],
)
def test_bad_scene_bodies_are_refused_with_what_is_wrong(client: TestClient, body: str, expected: str) -> None:
    r = client.post("/scenes", content=body, headers=JSON)
    assert r.status_code == 422, r.text
    assert expected in _detail(r)


def test_an_invalid_inline_scene_names_the_field(client: TestClient) -> None:
    scene = json.loads(one_arm_scene().model_dump_json())
    scene["objects"][0]["size"] = [-1, 0, 0]
    r = client.post("/scenes", json=scene, headers=AUTH)
    assert r.status_code == 422
    assert "objects.0.size" in _detail(r)


def test_an_infeasible_inline_scene_is_refused_with_its_reasons(client: TestClient) -> None:
    scene = json.loads(one_arm_scene().model_dump_json())
    scene["objects"][0]["start"]["pos"] = [0.95, 0.95, 0.03]  # out of the arm's reach
    for path, body in (("/scenes", scene), ("/jobs", {"scene": scene})):
        r = client.post(path, json=body, headers=AUTH)
        assert r.status_code == 422
        assert "infeasible scene" in _detail(r)
    assert client.get("/jobs").json()["items"] == []


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ({}, "exactly one of scene_id, scene or family"),
        ({"family": "husky", "scene_id": HEX}, "exactly one of"),
        ({"family": "husky", "drops": -1}, "drops"),
        ({"family": "husky", "plans": 0}, "plans"),
        ({"family": "husky", "depth": 9}, "depth"),
        ({"family": "husky", "budget_s": 0}, "budget_s"),
        ({"family": "husky", "speed": 3}, "speed"),
        ({"scene_id": "not-an-id"}, "scene_id"),
        ({"scene_id": HEX, "configs": 3}, "go with family"),
        ({"family": "kitchen"}, "'random', 'husky', 'conveyor' or 'shelf'"),
        ({"family": "husky", "robots": 4}, "family 'husky' takes exactly 2 robots; got 4"),
        ({"family": "husky", "drops": True}, "drops: Input should be a valid integer"),
    ],
)
def test_bad_job_bodies_are_refused_with_what_is_wrong(
    client: TestClient, body: dict[str, object], expected: str
) -> None:
    r = client.post("/jobs", json=body, headers=AUTH)
    assert r.status_code == 422, r.text
    assert expected in _detail(r)


@pytest.mark.parametrize(
    ("method", "path", "status"),
    [
        ("get", f"/scenes/{HEX}", 404),
        ("get", f"/plans/{HEX}", 404),
        ("get", f"/plans/{HEX}/trajectory", 404),
        ("get", "/plans/not-hex", 422),
        ("get", "/jobs/nope", 404),
        ("post", "/jobs/nope/cancel", 404),
        ("get", "/jobs/bad id!", 422),
    ],
)
def test_unknown_ids(client: TestClient, method: str, path: str, status: int) -> None:
    r = client.request(method, path, headers=AUTH)
    assert r.status_code == status, r.text
    _detail(r)


def test_a_job_on_an_unknown_scene_is_404_and_stores_no_job(client: TestClient) -> None:
    r = client.post("/jobs", json={"scene_id": HEX, **TINY_JOB}, headers=AUTH)
    assert r.status_code == 404 and HEX in _detail(r)
    assert client.get("/jobs").json()["items"] == []


@pytest.mark.parametrize(
    "query",
    [
        "/plans?limit=0", "/plans?limit=5000", "/plans?offset=-1", "/plans?limit=ten", "/plans?family=kitchen",
        "/plans?status=great", "/plans?colour=red", "/jobs?limit=0", "/jobs?offset=-2", "/jobs?state=asleep",
        f"/plans/{HEX}/trajectory?format=csv",
    ],
)
def test_bad_paging_and_filters(client: TestClient, query: str) -> None:
    r = client.get(query)
    assert r.status_code == 422, r.text
    _detail(r)


def test_an_oversized_body_is_refused(client: TestClient) -> None:
    r = client.post("/scenes", content=b"{" + b" " * (2 << 20) + b"}", headers=JSON)
    assert r.status_code == 413



def test_an_oversized_chunked_body_without_a_length_is_refused(client: TestClient) -> None:
    def chunks(n: int) -> Iterator[bytes]:
        yield b"{"
        for _ in range(n):
            yield b" " * 65536
        yield b"}"

    r = client.post("/scenes", content=chunks(40), headers=JSON)
    assert "content-length" not in r.request.headers and r.request.headers["transfer-encoding"] == "chunked"
    assert r.status_code == 413 and "request body over 1048576 bytes" in _detail(r)
    small = client.post("/scenes", content=chunks(1), headers=JSON)
    assert small.status_code == 422, small.text  # read whole and parsed: the scene is missing its fields
