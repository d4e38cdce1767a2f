"""Statistics over a few samples (25 dev images, a few dozen scenes): how sure a mean or a
difference is.

* `bootstrap_mean_ci`: percentile-bootstrap confidence interval of a mean, seeded.
* `exact_sign_test_p`: two-sided exact sign test, which is also the exact McNemar test on the
  discordant pairs of two paired success records.
"""

from __future__ import annotations

from math import comb

import numpy as np

__all__ = ["bootstrap_mean_ci", "exact_sign_test_p"]


def bootstrap_mean_ci(
    values, *, level: float = 0.95, n_resamples: int = 10_000, seed: int = 0
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of `values`.

    The values are resampled with replacement `n_resamples` times; the interval holds the
    central `level` of the resampled means. Resample independent units: for an augmented split
    those are the samples (each the mean over its copies), not the copies of one image.

    Args:
        values: 1-D, finite, at least 2 values.
        level: coverage in (0, 1).
        n_resamples: bootstrap resamples (>= 100).
        seed: seed of the resampling (the same seed gives the same interval).

    Returns:
        (low, high), in the units of `values`.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 1 or v.size < 2:
        raise ValueError(f"values must be 1-D with at least 2 entries; got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(
            f"values must be finite; entries {np.flatnonzero(~np.isfinite(v))} are not"
        )
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1); got {level!r}")
    if int(n_resamples) < 100:
        raise ValueError(f"n_resamples must be >= 100; got {n_resamples!r}")
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, size=(int(n_resamples), v.size))].mean(axis=1)
    tail = 50.0 * (1.0 - level)
    low, high = np.percentile(means, [tail, 100.0 - tail])
    return float(low), float(high)


def exact_sign_test_p(n_a: int, n_b: int) -> float:
    """Two-sided exact sign test: the chance, were both sides equally likely, of a split of
    n_a + n_b discordant pairs at least as uneven as (n_a, n_b); ties are left out beforehand."""
    if n_a < 0 or n_b < 0:
        raise ValueError(f"counts must be >= 0; got {n_a}, {n_b}")
    n = n_a + n_b
    if n == 0:
        return 1.0
    tail = sum(comb(n, i) for i in range(min(n_a, n_b) + 1)) / 2**n
    return min(1.0, 2.0 * tail)
