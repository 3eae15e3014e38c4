"""Spearman ρ, Kendall τ-b, pair accuracy, top-1 regret and time-to-best on small hand-computed cases."""

from __future__ import annotations

import math

import pytest

from services.learning.rank_metrics import (
    average_ranks,
    kendall,
    pair_accuracy,
    spearman,
    time_to_best,
    top1_regret,
)


def test_correlations_of_known_orders() -> None:
    assert spearman([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert kendall([1, 2, 3], [1, 3, 2]) == pytest.approx(1 / 3)
    assert average_ranks([5, 1, 5]).tolist() == [2.5, 1.0, 2.5]
    assert kendall([1, 1, 2], [1, 2, 3]) == pytest.approx(2 / math.sqrt(2 * 3))
    assert math.isnan(spearman([1, 1, 1], [1, 2, 3]))


def test_regret_and_time_to_best() -> None:
    assert top1_regret([3.0, 1.0, 2.0], [100, 120, 110]) == pytest.approx(0.2)
    assert top1_regret([1.0, 2.0], [100, 120]) == 0.0
    assert time_to_best([130, None, 101, 100], [1.0, 2.0, 3.0, 4.0], best=100) == pytest.approx(6.0)
    assert time_to_best([130, None], [1.0, 2.0], best=100) is None


def test_pair_accuracy_pools_the_pairs_within_each_group() -> None:
    # group 0: pairs (0,1) right, (0,2) right, (1,2) wrong; group 1: one pair, tied prediction; group 2: alone
    predicted = [1.0, 3.0, 2.0, 5.0, 5.0, 9.0]
    actual = [10, 20, 30, 7, 8, 1]
    groups = [0, 0, 0, 1, 1, 2]
    assert pair_accuracy(predicted, actual, groups) == pytest.approx((2 + 0.5) / 4)
    assert math.isnan(pair_accuracy([1.0, 2.0], [5, 5], [0, 0]))  # equal makespans: no pair to order
    assert math.isnan(pair_accuracy([2.0, 1.0], [1, 2], [0, 1]))  # one plan per group
