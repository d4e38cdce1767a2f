"""Success-count thresholds of the closed-loop regression tests, from measured success rates.

An episode repeats exactly on one machine, but another CPU's floating point (the contact
solver's, the network's) changes some scenes' outcomes: the grasp policy with its fingers open
on the way in grasped 324 of 360 new scenes on a 2-core AMD EPYC and 313 on a 2-core Intel Xeon
with AMX (docs/experiments.md). A threshold equal to one machine's count on the regression
scenes fails on the next machine.

The rule: a regression test over n scenes asserts at least `min_successes(n, rate)`
successes, the largest count k that a policy with the shipped policy's success rate `rate`
(measured on a sample larger than the test's) reaches with probability at least RELIABILITY,
the scenes taken as independent draws: P(Bin(n, rate) >= k) >= 0.99, computed exactly.

A threshold must also fail a broken policy: `separates(n, k, baseline)` holds when a policy at
the baseline's measured rate is expected to succeed on fewer than k of the n scenes
(n * baseline < k). Rates are fractions (successes / episodes), so the counts are exact.
"""

from __future__ import annotations

from fractions import Fraction
from math import comb

RELIABILITY = Fraction(99, 100)
"""The chance with which a policy at the measured rate passes a regression test."""

GRASP_SHIPPED_RATE = Fraction(182, 200)
"""`grasp_sim_resnet18` on the 200 grasp validation scenes: `rgb2dmp episodes --task grasp
--policy learned/checkpoints/grasp_sim_resnet18 --seeds 130000:130200 --workers 2 --json`
(2-core AMD EPYC)."""

GRASP_STRAIGHT_RATE = Fraction(64, 80)
"""The `straight` baseline (the target's centre along the arm's direction, no push; it reads the
ground truth) on the 80 new scenes: `rgb2dmp episodes --task grasp --policy straight --seeds
130300:130380 --workers 2 --json` (2-core AMD EPYC)."""

UNVEIL_RANDOM_VIEW_RATE = Fraction(395, 427)
"""`unveil_sim_side_net` on the 427 new random-view scenes: `rgb2dmp episodes --task unveil
--policy learned/checkpoints/unveil_sim_side_net --viewpoint random --workers 2 --json` over
`--seeds 5000:5027` and the random-view ranges of `EVAL_LARGE_SEEDS` (9000-9099, 9200-9299,
9400-9599). The default-view regression takes it too (no larger default-view sample)."""

UNVEIL_BUSY_RATE = Fraction(386, 417)
"""`unveil_sim_side_net` on the 417 new busy-background scenes: the same command with
`--background busy` over `--seeds 6000:6017` and the busy ranges of `EVAL_LARGE_SEEDS`
(9100-9199, 9300-9399, 9600-9799)."""

MOCKUP_RANDOM_VIEW_RATE = Fraction(67, 80)
"""`unveil_mockup_resnet18` on the mock-up vine's 80 new random-view scenes: `rgb2dmp episodes
--task unveil --vine mockup --policy learned/checkpoints/unveil_mockup_resnet18 --viewpoint
random --seeds 140000:140080 --workers 2 --json` (2-core AMD EPYC)."""

MOCKUP_BLIND_RATE = Fraction(28, 80)
"""One fixed path, the mean of the mock-up's default-view train demos, blind to the image, on
the same 80 scenes: `--policy path:examples/paths/mockup_mean_path.json`."""

UNVEIL_AT_REST_RATE = Fraction(0, 40)
"""Stems behind their resting leaves, 40 default-view scenes: none is 0.8 visible (the
measurement in `rgb2dmp.diagrams.unveil.success`): what a policy that leaves the leaves alone
gets."""

UNVEIL_DEFAULT_VIEW_ONLY_RATE = Fraction(15, 27)
"""A Resnet-DMP trained on 143 default-view demos only, on the 27 random-view table scenes
(docs/experiments.md, "More demos and random viewpoints")."""

UNVEIL_POOLED_BUSY_RATE = Fraction(0, 17)
"""A Resnet-DMP trained on 953 white-backboard demos only, on the 17 busy table scenes
(docs/experiments.md, "More demos and random viewpoints")."""

UNVEIL_IMAGE_ONLY_BUSY_RATE = Fraction(5, 17)
"""An image-only Resnet-DMP trained on rule-"camera" demos, on the 17 busy table scenes
(docs/experiments.md, "The viewpoint as input")."""


def at_least(n: int, k: int, rate: Fraction) -> Fraction:
    """P(X >= k) for X ~ Bin(n, rate), exact."""
    rate = Fraction(rate)
    return sum(
        (comb(n, i) * rate**i * (1 - rate) ** (n - i) for i in range(max(k, 0), n + 1)),
        Fraction(0),
    )


def min_successes(n: int, rate: Fraction, reliability: Fraction = RELIABILITY) -> int:
    """The largest k in [0, n] with P(Bin(n, rate) >= k) >= `reliability`."""
    if n < 1:
        raise ValueError(f"n must be >= 1; got {n!r}")
    if not 0 <= rate <= 1 or not 0 < reliability <= 1:
        raise ValueError(
            f"rate must be in [0, 1] and reliability in (0, 1]; got {rate}, {reliability}"
        )
    return max(k for k in range(n + 1) if at_least(n, k, rate) >= reliability)


def separates(n: int, threshold: int, baseline: Fraction) -> bool:
    """Whether a policy at the `baseline` rate is expected to succeed on fewer than `threshold`
    of `n` scenes."""
    return n * Fraction(baseline) < threshold
