"""The network: with a prior column it starts from a linear function of that column; without one it is the
head alone, and models saved before the prior existed load unchanged."""

from __future__ import annotations

import json

import pytest
import torch

from services.learning.features import columns
from services.learning.model import Architecture, MakespanNet

SPAN = columns(False, True).index("span")


def _batch(spans: list[float]) -> tuple[torch.Tensor, torch.Tensor]:
    torch.manual_seed(0)
    x = torch.randn(len(spans), 8, len(columns(False, True)))
    x[:, :, SPAN] = torch.tensor(spans).unsqueeze(-1)
    padding = torch.zeros(len(spans), 8, dtype=torch.bool)
    padding[:, 3:] = True
    return x, padding


def test_a_prior_column_alone_orders_by_that_column() -> None:
    net = MakespanNet(Architecture(n_features=len(columns(False, True)), prior_column=SPAN)).eval()
    assert net.prior is not None
    with torch.no_grad():
        last = net.head[-1]
        assert isinstance(last, torch.nn.Linear)
        last.weight.zero_()
        last.bias.zero_()
        net.prior.weight.fill_(0.5)
        net.prior.bias.fill_(0.1)
        x, padding = _batch([3.0, 1.0, 2.0])
        y = net(x, padding)
    assert torch.allclose(y, torch.tanh(0.5 * torch.tensor([3.0, 1.0, 2.0]) + 0.1))
    assert torch.argsort(y).tolist() == [1, 2, 0]


def test_a_new_prior_starts_at_zero_and_a_net_without_one_keeps_the_old_keys() -> None:
    width = len(columns(False, True))
    plain = MakespanNet(Architecture(n_features=width))
    assert plain.prior is None and not any(k.startswith("prior") for k in plain.state_dict())
    with_prior = MakespanNet(Architecture(n_features=width, prior_column=SPAN))
    assert set(with_prior.state_dict()) - set(plain.state_dict()) == {"prior.weight", "prior.bias"}
    with_prior.load_state_dict({**plain.state_dict(), "prior.weight": torch.zeros(1, 1), "prior.bias": torch.zeros(1)})
    x, padding = _batch([1.0, 2.0])
    with torch.no_grad():
        assert torch.allclose(with_prior.eval()(x, padding), plain.eval()(x, padding))
    assert Architecture.from_dict({"n_features": width}).prior_column is None


def test_a_prior_of_several_columns_is_one_linear_function_of_them() -> None:
    width = len(columns(False, True))
    arch = Architecture(n_features=width, prior_column=SPAN, prior_also=(0, 2))
    assert arch.prior_columns == (SPAN, 0, 2)
    assert Architecture.from_dict(json.loads(json.dumps(arch.to_dict()))) == arch
    net = MakespanNet(arch).eval()
    assert net.prior is not None and net.prior.weight.shape == (1, 3)
    x = torch.randn(4, 8, width)
    padding = torch.zeros(4, 8, dtype=torch.bool)
    with torch.no_grad():
        last = net.head[-1]
        assert isinstance(last, torch.nn.Linear)
        last.weight.zero_()
        last.bias.zero_()
        net.prior.weight.copy_(torch.tensor([[0.3, -0.2, 0.1]]))
        net.prior.bias.fill_(0.05)
        y = net(x, padding)
    expected = torch.tanh(0.3 * x[:, 0, SPAN] - 0.2 * x[:, 0, 0] + 0.1 * x[:, 0, 2] + 0.05)
    assert torch.allclose(y, expected, atol=1e-6)
    with pytest.raises(ValueError, match="prior_also extends prior_column"):
        Architecture(n_features=width, prior_also=(0,))


def test_an_anchored_prior_predicts_the_best_linear_fit_of_its_column() -> None:
    width = len(columns(False, True))
    net = MakespanNet(Architecture(n_features=width, prior_column=SPAN, prior_also=(0,)))
    x, padding = _batch([3.0, 1.0, 2.0, 5.0, 4.0])
    net.set_normalisation(torch.full((width,), 1.0), torch.full((width,), 2.0), 100.0)
    # targets exactly linear in the standardised span, before the Tanh; column 0 adds nothing
    z = (x[:, 0, SPAN] - 1.0) / 2.0
    y = torch.tanh(0.4 * z - 0.2)
    net.anchor_prior(x, y)
    assert net.prior is not None
    assert net.prior.weight[0, 0].item() == pytest.approx(0.4, abs=1e-4)
    assert net.prior.weight[0, 1].item() == pytest.approx(0.0, abs=1e-4)
    with torch.no_grad():
        assert torch.allclose(net.eval()(x, padding), y, atol=1e-4)
    with pytest.raises(ValueError, match="no prior to anchor"):
        MakespanNet(Architecture(n_features=width)).anchor_prior(x, y)
