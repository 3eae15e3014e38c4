"""The registry: weights on disk with their sha256, refused when the file changed; one active model per scope."""

from __future__ import annotations

import json

import pytest
import torch

from schemas.records import ModelRecord
from services.dataset.store import DatasetStore
from services.learning import registry
from services.learning.errors import ModelIntegrityError, NoActiveModelError
from services.learning.model import Architecture, MakespanNet


def _net(seed: int) -> MakespanNet:
    torch.manual_seed(seed)
    return MakespanNet(Architecture(n_features=67, d_model=16, heads=2, layers=1, feedforward=32, head_hidden=8))


def _register(store: DatasetStore, seed: int, scope: str = "conveyor", activate: bool = True) -> ModelRecord:
    return registry.register(store, _net(seed), scope, objective="mse", metrics={"x": float("nan")},
                             data_summary={"plans": seed}, plans_seen=seed, activate=activate)


def test_weights_round_trip_with_their_hash(backend_store: DatasetStore) -> None:
    record = _register(backend_store, 1)
    assert record.weights_file is not None and record.weights_file.startswith("models/conveyor/")
    path = backend_store.root / record.weights_file
    assert path.is_file() and not list(path.parent.glob("*.tmp"))
    net = registry.load(backend_store, record)
    for name, value in _net(1).state_dict().items():
        assert torch.equal(net.state_dict()[name], value)
    assert json.loads(record.metrics) == {"x": None}


def test_a_weight_file_whose_hash_does_not_match_is_refused(store: DatasetStore) -> None:
    record = _register(store, 2)
    assert record.weights_file is not None
    path = store.root / record.weights_file
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ModelIntegrityError, match="refusing to load"):
        registry.load(store, record)
    path.unlink()
    with pytest.raises(ModelIntegrityError, match="cannot read"):
        registry.load(store, record)
    outside = record.model_copy(update={"weights_file": "../elsewhere.pt"})
    with pytest.raises(ModelIntegrityError, match="not a relative path under models/"):
        registry.load(store, outside)


def test_one_active_model_per_scope_and_the_swap(backend_store: DatasetStore) -> None:
    with pytest.raises(NoActiveModelError, match="train one"):
        registry.active(backend_store, "conveyor")
    first = _register(backend_store, 3)
    other_scope = _register(backend_store, 4, scope="unified")
    second = _register(backend_store, 5)
    assert registry.active(backend_store, "conveyor").version == second.version
    assert registry.active(backend_store, "unified").version == other_scope.version
    inactive = _register(backend_store, 6, activate=False)
    assert registry.active(backend_store, "conveyor").version == second.version
    registry.activate(backend_store, first.version)
    actives = [m for m in registry.list_models(backend_store, "conveyor") if m.active]
    assert [m.version for m in actives] == [first.version]
    assert registry.latest(backend_store, "conveyor") is not None
    assert {m.version for m in registry.list_models(backend_store)} == {
        first.version, second.version, other_scope.version, inactive.version
    }


def test_what_padded_rows_hold_changes_no_prediction() -> None:
    net = _net(9).eval()
    x = torch.randn(3, 8, 67)
    padding = torch.ones(3, 8, dtype=torch.bool)
    padding[0, :2] = padding[1, :3] = padding[2, :1] = False
    with torch.no_grad():
        short = net(x, padding)
        x_noise = x.clone()
        x_noise[padding] = 5.0
        assert torch.allclose(net(x_noise, padding), short, atol=1e-6)
