"""Target scaling (thesis eq. 3.5 and 3.6) and the losses logged and optimised (eq. 3.4, 3.7, 3.8, pairwise).

Makespans Y (steps) map linearly to y ∈ [−1, 1] with Y_min = 0 and Y_max = the largest training makespan
plus :data:`Y_MAX_MARGIN`, so the network's Tanh output never has to saturate.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import Tensor

Y_MAX_MARGIN = 400.0
Y_MIN = 0.0
Objective = Literal["mse", "pairwise"]
OBJECTIVES: tuple[str, ...] = ("mse", "pairwise")
PAIR_SCALE_STEPS = 10.0
"""A predicted gap of this many steps between two sequences counts as a confident order (logit 1)."""
PAIR_WEIGHT = 1.0


def y_max_for(makespans: Tensor) -> float:
    return float(makespans.max()) + Y_MAX_MARGIN


def scale(Y: Tensor, y_max: float | Tensor) -> Tensor:
    """Eq. 3.5: makespan (steps) → y ∈ [−1, 1]."""
    return (Y - Y_MIN) / (y_max - Y_MIN) * 2.0 - 1.0


def unscale(y: Tensor, y_max: float | Tensor) -> Tensor:
    """Eq. 3.6: network output → makespan (steps)."""
    return (y + 1.0) / 2.0 * (y_max - Y_MIN) + Y_MIN


def mse(y_hat: Tensor, y: Tensor) -> Tensor:
    """Eq. 3.4 on scaled makespans."""
    return torch.mean((y_hat - y) ** 2)


def avg_scaled(y_hat: Tensor, y: Tensor, y_max: float | Tensor) -> Tensor:
    """Eq. 3.7: mean absolute error in steps."""
    return torch.mean(torch.abs(unscale(y_hat, y_max) - unscale(y, y_max)))


def avg_normalized(y_hat: Tensor, y: Tensor) -> Tensor:
    """Eq. 3.8: mean absolute error on scaled makespans."""
    return torch.mean(torch.abs(y_hat - y))


def pairwise(y_hat: Tensor, y: Tensor, groups: Tensor, y_max: float | Tensor) -> Tensor:
    """RankNet loss over the pairs of one configuration (``groups`` equal) with different makespans.

    For a pair where i is faster than j, ``softplus(−(Ŷ_j − Ŷ_i) / PAIR_SCALE_STEPS)``; zero when the batch
    holds no such pair.
    """
    Y_hat = unscale(y_hat, y_max)
    same = groups.unsqueeze(0) == groups.unsqueeze(1)
    slower = y.unsqueeze(0) > y.unsqueeze(1)  # [i, j]: j slower than i
    return _ranknet(Y_hat.unsqueeze(0) - Y_hat.unsqueeze(1), same & slower, y_hat)


def failure_pairs(
    y_hat: Tensor, groups: Tensor, failed_hat: Tensor, failed_groups: Tensor, y_max: float | Tensor
) -> Tensor:
    """The RankNet loss of :func:`pairwise` over pairs (success i, failure j) of one configuration, j taken as
    the slower; zero when the batch holds no such pair."""
    pairs = groups.unsqueeze(1) == failed_groups.unsqueeze(0)  # [i, j]: success i, failure j, same group
    gap = unscale(failed_hat, y_max).unsqueeze(0) - unscale(y_hat, y_max).unsqueeze(1)
    return _ranknet(gap, pairs, y_hat)


def _ranknet(gap_steps: Tensor, pairs: Tensor, like: Tensor) -> Tensor:
    """``softplus(−gap / PAIR_SCALE_STEPS)`` over ``pairs``, ``gap`` the predicted slower minus the faster in steps;
    a zero that keeps ``like``'s graph when there is no pair."""
    if not bool(pairs.any()):
        return like.sum() * 0.0
    return torch.nn.functional.softplus(-gap_steps[pairs] / PAIR_SCALE_STEPS).mean()


def objective_loss(objective: str, y_hat: Tensor, y: Tensor, groups: Tensor, y_max: float | Tensor) -> Tensor:
    """What training minimises: MSE alone, or MSE plus the pairwise ranking loss (calibrated and ordered)."""
    loss = mse(y_hat, y)
    if objective == "pairwise":
        loss = loss + PAIR_WEIGHT * pairwise(y_hat, y, groups, y_max)
    return loss
