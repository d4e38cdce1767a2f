"""The regression thresholds' rule (`thresholds`): exact binomial bounds, and every closed-loop
regression test's threshold reached at the shipped policy's rate and missed by a broken one."""

from __future__ import annotations

from fractions import Fraction

import pytest
import test_episodes as unveil_tests
from thresholds import (
    MOCKUP_BLIND_RATE,
    MOCKUP_RANDOM_VIEW_RATE,
    RELIABILITY,
    UNVEIL_AT_REST_RATE,
    UNVEIL_BUSY_RATE,
    UNVEIL_DEFAULT_VIEW_ONLY_RATE,
    UNVEIL_IMAGE_ONLY_BUSY_RATE,
    UNVEIL_POOLED_BUSY_RATE,
    UNVEIL_RANDOM_VIEW_RATE,
    at_least,
    min_successes,
    separates,
)


def test_the_binomial_tail_is_exact():
    assert at_least(3, 0, Fraction(1, 3)) == 1
    assert at_least(3, 3, Fraction(1, 2)) == Fraction(1, 8)
    assert at_least(3, 2, Fraction(1, 2)) == Fraction(1, 2)
    assert at_least(4, 5, Fraction(1, 2)) == 0


@pytest.mark.parametrize(
    ("n", "rate", "expected"),
    [(12, Fraction(182, 200), 8), (48, Fraction(182, 200), 39), (6, Fraction(395, 427), 4)],
)
def test_the_threshold_is_the_largest_count_reached_with_the_reliability(n, rate, expected):
    k = min_successes(n, rate)
    assert k == expected
    assert at_least(n, k, rate) >= RELIABILITY > at_least(n, k + 1, rate)


def test_certain_and_hopeless_rates_give_all_or_none():
    assert min_successes(10, Fraction(1)) == 10
    assert min_successes(10, Fraction(0)) == 0
    with pytest.raises(ValueError, match="n must be"):
        min_successes(0, Fraction(1, 2))
    with pytest.raises(ValueError, match="rate must be"):
        min_successes(5, Fraction(3, 2))


@pytest.mark.parametrize(
    ("seeds", "threshold", "shipped", "broken"),
    [
        (
            unveil_tests.REGRESSION_SEEDS,
            unveil_tests.REGRESSION_MIN_SUCCESSES,
            UNVEIL_RANDOM_VIEW_RATE,
            [UNVEIL_AT_REST_RATE],
        ),
        (
            unveil_tests.RANDOM_VIEW_SEEDS,
            unveil_tests.RANDOM_VIEW_MIN_SUCCESSES,
            UNVEIL_RANDOM_VIEW_RATE,
            [UNVEIL_AT_REST_RATE, UNVEIL_DEFAULT_VIEW_ONLY_RATE],
        ),
        (
            unveil_tests.BUSY_SEEDS,
            unveil_tests.BUSY_MIN_SUCCESSES,
            UNVEIL_BUSY_RATE,
            [UNVEIL_AT_REST_RATE, UNVEIL_POOLED_BUSY_RATE, UNVEIL_IMAGE_ONLY_BUSY_RATE],
        ),
        (
            unveil_tests.MOCKUP_RANDOM_VIEW_SEEDS,
            unveil_tests.MOCKUP_MIN_SUCCESSES,
            MOCKUP_RANDOM_VIEW_RATE,
            [UNVEIL_AT_REST_RATE, MOCKUP_BLIND_RATE],
        ),
    ],
    ids=["default-view", "random-view", "busy", "mockup-random-view"],
)
def test_each_unveil_threshold_holds_at_the_shipped_rate_and_fails_broken_policies(
    seeds, threshold, shipped, broken
):
    n = len(seeds)
    assert threshold == min_successes(n, shipped) and 0 < threshold < n
    for rate in broken:
        assert separates(n, threshold, rate), rate
