"""``/rank`` and ``/models`` over HTTP: ordered answers with the model version, 4xx for what does not fit."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from retamp.settings import Settings
from schemas.records import ConfigurationRecord
from services.dataset.store import DatasetStore
from services.learning.trainer import train_and_register
from services.learning.training import TrainParams
from tests.api.conftest import AUTH, Recorder
from tests.services.learning import factory

TINY = TrainParams(scope="conveyor", epochs=3, batch_size=16, d_model=32, layers=1, heads=2, members=1)


@pytest.fixture
def trained(settings: Settings) -> Iterator[tuple[list[ConfigurationRecord], str]]:
    with DatasetStore(settings) as store:
        configs = factory.fill(store, configs=4)
        version = train_and_register(store, TINY).record.version
    yield configs, version


def _sequences() -> list[dict[str, object]]:
    return [s.model_dump(mode="json") for s in factory.sequences(("r0", "r1"), ("b0", "b1"))]


def test_rank_without_a_model_or_with_an_unknown_scope_is_4xx(client: TestClient) -> None:
    res = client.post("/rank", json={"configuration": {"family": "husky", "seed": 1}})
    assert res.status_code == 404 and "no active model for scope 'husky'" in res.json()["detail"]
    res = client.post("/rank", json={"configuration": {"family": "husky", "seed": 1}, "scope": "kitchen"})
    assert res.status_code == 422 and "unified" in res.json()["detail"]
    res = client.post("/rank", json={"configuration": "f" * 64})
    assert res.status_code == 404
    assert client.post("/rank", json={"configuration": {"family": "husky"}}).status_code == 422
    assert client.post("/rank", json={}).status_code == 422


def test_rank_orders_the_given_sequences(client: TestClient, trained: tuple[list[ConfigurationRecord], str]) -> None:
    configs, version = trained
    scene = configs[0].scene_config().model_dump(mode="json")
    res = client.post("/rank", json={"configuration": scene, "sequences": _sequences()})
    assert res.status_code == 200, res.text
    body = res.json()
    assert body["model_version"] == version and body["scope"] == "conveyor" and not body["enumerated"]
    predicted = [r["predicted_makespan"] for r in body["ranked"]]
    assert len(predicted) == 32 and predicted == sorted(predicted)
    assert [r["rank"] for r in body["ranked"]] == list(range(32))
    by_id = client.post("/rank", json={"configuration": configs[0].configuration_id, "sequences": _sequences()})
    assert by_id.status_code == 200 and by_id.json()["ranked"] == body["ranked"]
    unified = client.post("/rank", json={"configuration": scene, "sequences": _sequences(), "scope": "unified"})
    assert unified.status_code == 404


def test_rank_with_a_model_of_stale_columns_is_409(settings: Settings, client: TestClient) -> None:
    with DatasetStore(settings) as store:
        configs = factory.fill(store, configs=2)
        version = factory.stale_waiting_model(store).version
    scene = configs[0].scene_config().model_dump(mode="json")
    res = client.post("/rank", json={"configuration": scene, "sequences": _sequences()})
    assert res.status_code == 409 and f"model {version} was trained on revision" in res.json()["detail"]
    assert client.get(f"/models/{version}").status_code == 200


def test_rank_refuses_a_sequence_that_does_not_fit(
    client: TestClient, trained: tuple[list[ConfigurationRecord], str]
) -> None:
    configs, _ = trained
    scene = configs[0].scene_config().model_dump(mode="json")
    bad = {"tasks": [{"type": "pick", "robots": ["r7"], "object": "b0"}, {"type": "pick", "robots": ["r0"],
                                                                          "object": "b1"}]}
    res = client.post("/rank", json={"configuration": scene, "sequences": [_sequences()[0], bad]})
    assert res.status_code == 422 and "sequence 1" in res.json()["detail"] and "'r7'" in res.json()["detail"]
    res = client.post("/rank", json={"configuration": scene, "scope": "shelf", "sequences": _sequences()})
    assert res.status_code == 422 and "does not fit a 'conveyor' configuration" in res.json()["detail"]
    res = client.post("/rank", json={"configuration": scene, "sequences": _sequences(), "model_version": "nope"})
    assert res.status_code == 404


def test_models_registry_and_training_requests(
    client: TestClient, recorder: Recorder, trained: tuple[list[ConfigurationRecord], str]
) -> None:
    _, version = trained
    listed = client.get("/models").json()
    assert [m["version"] for m in listed] == [version] and listed[0]["active"]
    one = client.get(f"/models/{version}").json()
    assert one["data_summary"]["plans"] == 4 * 32 and one["architecture"]["d_model"] == 32
    assert client.get("/models/nope").status_code == 404
    assert client.get("/models", params={"scope": "kitchen"}).status_code == 422
    assert client.post("/models/train", json={"scope": "conveyor"}).status_code == 401
    res = client.post("/models/train", json={"scope": "conveyor", "epochs": 2}, headers=AUTH)
    assert res.status_code == 202 and res.json()["task"] == "retamp.train"
    (name, args), = recorder.sent
    assert name == "retamp.train" and args[:4] == ("conveyor", True, 2, "pairwise") and args[5] is False
    joint = client.post("/models/train", json={"scope": "conveyor", "joint_replay": True}, headers=AUTH)
    assert joint.status_code == 202
    assert recorder.sent[-1][1][5] is True and recorder.sent[-1][1][6] is False
    both = client.post("/models/train", json={"scope": "conveyor", "joint_replay": True, "waiting_replay": True},
                       headers=AUTH)
    assert both.status_code == 202 and recorder.sent[-1][1][5:] == (True, True, False, 1)
    anchored = client.post("/models/train", json={"scope": "conveyor", "anchored_prior": True, "stop_window": 5},
                           headers=AUTH)
    assert anchored.status_code == 202 and recorder.sent[-1][1][7:] == (True, 5)
    assert client.post("/models/train", json={"stop_window": 0}, headers=AUTH).status_code == 422
    alone = client.post("/models/train", json={"scope": "conveyor", "waiting_replay": True}, headers=AUTH)
    assert alone.status_code == 422 and "needs joint_replay" in alone.text
    assert len(recorder.sent) == 4
    assert client.post("/models/train", json={"scope": "kitchen"}, headers=AUTH).status_code == 422
    assert client.post("/models/train", json={"objective": "l1"}, headers=AUTH).status_code == 422
