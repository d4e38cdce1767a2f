import numpy as np
import pytest

from rgb2dmp.system.sample_stats import bootstrap_mean_ci, exact_sign_test_p


def test_exact_sign_test_p_values():
    p = exact_sign_test_p
    assert p(0, 0) == 1.0 and p(3, 3) == 1.0
    assert p(5, 0) == pytest.approx(2 / 32) and p(0, 5) == p(5, 0)
    assert p(7, 5) == pytest.approx(0.774, abs=1e-3)  # 2 * P(X <= 5), X ~ B(12, 1/2)
    with pytest.raises(ValueError, match=">= 0"):
        p(-1, 2)


def test_bootstrap_interval_holds_the_mean_and_is_seeded():
    values = np.random.default_rng(3).normal(15.0, 11.0, size=25)
    low, high = bootstrap_mean_ci(values, seed=1)
    assert low < values.mean() < high
    # The normal approximation: mean +- 1.96 standard errors (population std, as the bootstrap).
    half = 1.96 * values.std() / np.sqrt(values.size)
    assert high - low == pytest.approx(2 * half, rel=0.1)
    assert bootstrap_mean_ci(values, seed=1) == (low, high)
    assert bootstrap_mean_ci(values, seed=2) != (low, high)
    narrow = bootstrap_mean_ci(values, level=0.5, seed=1)
    assert low < narrow[0] < narrow[1] < high


def test_bootstrap_of_equal_values_is_a_point():
    assert bootstrap_mean_ci([4.0, 4.0, 4.0]) == (4.0, 4.0)


@pytest.mark.parametrize(
    "values, kwargs, match",
    [
        ([1.0], {}, "at least 2"),
        ([[1.0, 2.0]], {}, "1-D"),
        ([1.0, float("nan"), 2.0], {}, r"entries \[1\]"),
        ([1.0, 2.0], {"level": 1.0}, "level"),
        ([1.0, 2.0], {"n_resamples": 10}, "n_resamples"),
    ],
)
def test_bootstrap_refuses_bad_input(values, kwargs, match):
    with pytest.raises(ValueError, match=match):
        bootstrap_mean_ci(values, **kwargs)
