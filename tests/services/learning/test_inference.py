"""The frozen graphs that rank give the trained network's outputs, for every length and batch size."""

from __future__ import annotations

import torch

from services.learning.features import MAX_TASKS
from services.learning.inference import FrozenModel
from services.learning.model import Architecture, build_net


def _batch(batch: int, length: int, width: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(batch, MAX_TASKS, width, generator=g)
    padding = torch.ones(batch, MAX_TASKS, dtype=torch.bool)
    lengths = torch.randint(1, length + 1, (batch,), generator=g)
    lengths[0] = length
    for b, n in enumerate(lengths.tolist()):
        padding[b, :n] = False
    return x * (~padding).unsqueeze(-1), padding


def test_frozen_graphs_match_the_eager_network() -> None:
    torch.manual_seed(0)
    for members in (1, 2):
        net = build_net(Architecture(n_features=9, d_model=16, heads=2, feedforward=32, head_hidden=8,
                                     members=members, prior_column=8)).eval()
        frozen = FrozenModel(net)
        for length in (3, 1, MAX_TASKS, 3):
            for batch in (1, 5, 40):  # traced at one batch size, called at others
                x, padding = _batch(batch, length, 9, seed=length * 100 + batch)
                with torch.inference_mode():
                    assert torch.allclose(frozen(x, padding), net(x, padding), atol=1e-6)
        assert sorted(frozen._graphs) == [1, 3, MAX_TASKS]
        assert frozen.y_max is net.y_max and frozen.arch == net.arch

