"""Ranking quality: Spearman ρ, Kendall τ-b, top-1 regret and time-to-best (pure numpy, ties handled)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

BEST_TOLERANCE = 0.01
"""A plan within 1 % of the best makespan counts as having found the best."""


def average_ranks(values: ArrayLike) -> np.ndarray:
    """Ranks 1…n, ties sharing their mean rank."""
    x = np.asarray(values, dtype=np.float64)
    order = np.argsort(x, kind="mergesort")
    ranks = np.empty(len(x), dtype=np.float64)
    sorted_x = x[order]
    i = 0
    while i < len(x):
        j = i
        while j + 1 < len(x) and sorted_x[j + 1] == sorted_x[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    return ranks


def spearman(a: ArrayLike, b: ArrayLike) -> float:
    """Spearman's ρ (Pearson correlation of average ranks); NaN when either side is constant or n < 2."""
    ra, rb = average_ranks(a), average_ranks(b)
    if len(ra) < 2 or ra.std() == 0.0 or rb.std() == 0.0:
        return math.nan
    return float(np.corrcoef(ra, rb)[0, 1])


def kendall(a: ArrayLike, b: ArrayLike) -> float:
    """Kendall's τ-b; NaN when either side is constant or n < 2."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(x) < 2:
        return math.nan
    sx, sy = _pair_signs(x), _pair_signs(y)
    concordance = float(np.sum(sx * sy))
    denom = math.sqrt(float(np.sum(sx != 0)) * float(np.sum(sy != 0)))
    return math.nan if denom == 0.0 else concordance / denom


def _pair_signs(x: np.ndarray) -> np.ndarray:
    """sign(x_i − x_j) for every pair i < j, in ``np.triu_indices`` order."""
    upper = np.triu_indices(len(x), k=1)
    return np.sign(x[:, None] - x[None, :])[upper]


def top1_regret(predicted: ArrayLike, actual: ArrayLike) -> float:
    """Relative excess of the makespan of the predicted-best candidate over the best one: (Y_top − Y*) / Y*."""
    p, y = np.asarray(predicted, dtype=np.float64), np.asarray(actual, dtype=np.float64)
    best = float(y.min())
    chosen = float(y[int(np.argmin(p))])
    return (chosen - best) / best if best > 0 else 0.0


def time_to_best(
    makespans: Sequence[float | None], compute_s: Sequence[float], best: float, tolerance: float = BEST_TOLERANCE
) -> float | None:
    """Cumulative compute time until a plan within ``tolerance`` of ``best`` is found, in the order given;
    None when no such plan comes (failed attempts, ``None`` makespans, still cost their time)."""
    total = 0.0
    for makespan, t in zip(makespans, compute_s, strict=True):
        total += t
        if makespan is not None and makespan <= best * (1.0 + tolerance):
            return total
    return None


def pair_accuracy(predicted: ArrayLike, actual: ArrayLike, groups: ArrayLike) -> float:
    """Share of the pairs of one group (configuration) with different actual values that the prediction orders
    the same way (a tied prediction counts half), pooled over all groups; NaN when there is no such pair.
    Unlike a median of per-group ρ it uses groups of two and does not jump with a handful of groups."""
    p, y, g = (np.asarray(v) for v in (predicted, actual, groups))
    agree = 0.0
    pairs = 0
    for group in np.unique(g):
        rows = np.flatnonzero(g == group)
        if len(rows) < 2:
            continue
        dy, dp = _pair_signs(y[rows]), _pair_signs(p[rows])
        differ = dy != 0
        pairs += int(differ.sum())
        agree += float(np.sum((dp * dy)[differ] > 0)) + 0.5 * float(np.sum(dp[differ] == 0))
    return agree / pairs if pairs else math.nan
