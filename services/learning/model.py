"""The makespan network (thesis §3.2.1, Fig. 3.6): tokenizer → Transformer encoder → regression head.

Beyond the figure: the feature standardisation (mean and std of the training rows) and the target scale
Y_max are buffers, so one state dict is all a loaded model needs; and a learned position embedding is added
to the tokens, since a sequence's order is its priority and an encoder without positions cannot see it.
With ``prior_column`` (the derived makespan proxy ``span``), a learned linear function of that column is
added before the head's Tanh: the network learns what the geometric proxy misses, and where its correction
is small it ranks like the proxy. ``prior_also`` adds more columns to that linear function (the waiting
replay's beside the joint replay's: which of the two proxies ranks a family better is then learned).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from services.learning.features import MAX_TASKS


def kept_rows(padding: Tensor) -> int:
    """Rows a forward pass keeps: up to the longest sequence of the batch (at least one)."""
    return max(1, int((~padding).sum(dim=1).max()))


@dataclass(frozen=True)
class Architecture:
    """The shape of a network; stored with the model so its weights can be loaded again."""

    n_features: int
    d_model: int = 128
    heads: int = 4
    layers: int = 1
    """Encoder layers: one, as in thesis §3.2.1 (on held-out random configurations a second one ranked within
    the spread between training seeds, and it doubles the cost of a forward pass)."""
    feedforward: int = 256
    head_hidden: int = 64
    dropout: float = 0.1
    members: int = 1
    """Networks of this shape trained from different seeds whose outputs are averaged (1: a single one)."""
    prior_column: int | None = None
    """Input column whose standardised value, scaled and shifted by two learned numbers, is added to the
    head's output before its Tanh (None: the head alone)."""
    prior_also: tuple[int, ...] = ()
    """More input columns of the prior's linear function (with ``prior_column``)."""

    wait_revision: int | None = None
    """:data:`~services.learning.joint_replay.WAIT_REVISION` of the waiting replay's columns it was trained on
    (None: it has none; a stored model that says nothing predates the stamp, so it is revision 1)."""

    def __post_init__(self) -> None:
        if self.prior_also and self.prior_column is None:
            raise ValueError("prior_also extends prior_column, which is not set")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Architecture:
        return cls(**{"wait_revision": 1, **data, "prior_also": tuple(data.get("prior_also", ()))})

    @property
    def prior_columns(self) -> tuple[int, ...]:
        """The columns of the prior's linear function, ``prior_column`` first (none without a prior)."""
        return () if self.prior_column is None else (self.prior_column, *self.prior_also)


class MakespanNet(nn.Module):
    """Predicts the scaled makespan y ∈ (−1, 1) of a padded batch of task sequences."""

    feature_mean: Tensor
    feature_std: Tensor
    y_max: Tensor

    def __init__(self, arch: Architecture) -> None:
        super().__init__()
        if arch.members != 1:
            raise ValueError("a MakespanNet is one member; build an ensemble with build_net")
        self.arch = arch
        self.register_buffer("feature_mean", torch.zeros(arch.n_features))
        self.register_buffer("feature_std", torch.ones(arch.n_features))
        self.register_buffer("y_max", torch.tensor(1.0))
        self.tokenizer = nn.Sequential(nn.Linear(arch.n_features, arch.d_model), nn.LayerNorm(arch.d_model))
        self.position = nn.Parameter(torch.zeros(MAX_TASKS, arch.d_model))
        layer = nn.TransformerEncoderLayer(
            arch.d_model, arch.heads, arch.feedforward, arch.dropout, batch_first=True
        )
        self.encoder = nn.TransformerEncoder(layer, arch.layers, enable_nested_tensor=False)
        self.head = nn.Sequential(
            nn.Linear(arch.d_model, arch.head_hidden),
            nn.ReLU(),
            nn.Linear(arch.head_hidden, arch.head_hidden),
            nn.ReLU(),
            nn.Linear(arch.head_hidden, 1),
        )
        self.prior = nn.Linear(len(arch.prior_columns), 1) if arch.prior_column is not None else None
        if self.prior is not None:
            nn.init.zeros_(self.prior.weight)
            nn.init.zeros_(self.prior.bias)

    def set_normalisation(self, mean: Tensor, std: Tensor, y_max: float) -> None:
        """Standardise features by the training rows; a column constant there (std 0) is only centred."""
        self.feature_mean.copy_(mean)
        self.feature_std.copy_(torch.where(std > 1e-6, std, torch.ones_like(std)))
        self.y_max.fill_(y_max)

    def anchor_prior(self, x: Tensor, y: Tensor) -> None:
        """Start from the prior alone: its linear function fitted by least squares to ``y`` (in the Tanh's
        input) over the sequences ``x``, and the head's output layer at zero. The untrained network then
        predicts what the proxy's best linear fit predicts, and training learns only the correction (on a few
        dozen configurations a correction learned from random weights ranked below the untrained proxy)."""
        if self.prior is None:
            raise ValueError("the network has no prior to anchor")
        z = ((x[:, 0] - self.feature_mean) / self.feature_std)[:, list(self.arch.prior_columns)]
        design = np.hstack([z.double().numpy(), np.ones((len(z), 1))])
        target = np.arctanh(y.double().clamp(-0.99, 0.99).numpy())
        solution = np.linalg.lstsq(design, target, rcond=None)[0]
        output: nn.Linear = self.head[-1]  # type: ignore[assignment]
        with torch.no_grad():
            self.prior.weight.copy_(torch.from_numpy(solution[:-1]).to(self.prior.weight.dtype).unsqueeze(0))
            self.prior.bias.fill_(float(solution[-1]))
            nn.init.zeros_(output.weight)
            nn.init.zeros_(output.bias)

    def forward(self, x: Tensor, padding: Tensor) -> Tensor:
        """``x`` B×8×N_f, ``padding`` B×8 (True on padded rows) → B outputs in (−1, 1).

        Rows past the longest sequence of the batch are all padding and masked anyway, so they are cut
        before the encoder (same result, less work).
        """
        length = kept_rows(padding)
        x, padding = x[:, :length], padding[:, :length]
        valid = (~padding).unsqueeze(-1).to(x.dtype)
        z = (x - self.feature_mean) / self.feature_std * valid
        tokens = self.tokenizer(z) + self.position[:length]
        encoded = self.encoder(tokens, src_key_padding_mask=padding)
        pooled = (encoded * valid).sum(dim=1) / valid.sum(dim=1).clamp(min=1.0)
        pre = self.head(pooled)
        if self.prior is not None:
            pre = pre + self.prior(z[:, 0, list(self.arch.prior_columns)])
        out: Tensor = torch.tanh(pre).squeeze(-1)
        return out


class MakespanEnsemble(nn.Module):
    """The mean of several :class:`MakespanNet` outputs: members trained from different seeds disagree most
    where the data says least, and their mean ranks more steadily than any one of them."""

    def __init__(self, arch: Architecture, members: list[MakespanNet] | None = None) -> None:
        super().__init__()
        if arch.members < 2:
            raise ValueError("an ensemble needs at least two members")
        self.arch = arch
        one = replace(arch, members=1)
        nets = members if members is not None else [MakespanNet(one) for _ in range(arch.members)]
        if len(nets) != arch.members or any(n.arch != one for n in nets):
            raise ValueError(f"an ensemble of {arch.members} needs that many members of one architecture")
        self.members = nn.ModuleList(nets)

    @property
    def y_max(self) -> Tensor:
        """The target scale; every member is trained on the same split, so they share it."""
        first: MakespanNet = self.members[0]  # type: ignore[assignment]
        return first.y_max

    def forward(self, x: Tensor, padding: Tensor) -> Tensor:
        """The members' mean output (B values in (−1, 1))."""
        return torch.stack([member(x, padding) for member in self.members]).mean(dim=0)


MakespanModel = MakespanNet | MakespanEnsemble
"""What the registry stores and the ranker runs."""


def build_net(arch: Architecture) -> MakespanModel:
    """An untrained network of ``arch``: a single one, or an ensemble when ``arch.members > 1``."""
    return MakespanNet(arch) if arch.members == 1 else MakespanEnsemble(arch)
