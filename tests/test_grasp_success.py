"""Closed-loop grasp success of the shipped grasp policy on fixed new scenes (marked slow): the
segmenter finds the target, the 4-channel Resnet-DMP predicts the push-and-grasp, the station
executes it, looks after the lift, sets a neighbour grasped instead aside, and tries a second
time after that or an empty grasp. Its threshold comes from the measured rates (`thresholds`)."""

from __future__ import annotations

import argparse

import pytest
from conftest import CHECKPOINTS
from thresholds import GRASP_SHIPPED_RATE, GRASP_STRAIGHT_RATE, min_successes, separates

from rgb2dmp.diagrams.episodes.runner import run_episodes
from rgb2dmp.diagrams.episodes.seeds import GRASP_TEST_SEEDS
from rgb2dmp.diagrams.grasp.task import GraspTask

SHIPPED = CHECKPOINTS / "grasp_sim_resnet18"
REGRESSION_SEEDS = range(GRASP_TEST_SEEDS.start, GRASP_TEST_SEEDS.start + 48)
"""Twelve scenes of each target kind that no model was trained or chosen on: the fewest (in
fours) whose threshold a policy at the `straight` baseline's rate is expected to miss."""
REGRESSION_MIN_SUCCESSES = min_successes(len(REGRESSION_SEEDS), GRASP_SHIPPED_RATE)
"""39 of the 48: what a policy at the shipped policy's validation rate (182/200) grasps with
probability >= 0.99 (`thresholds.min_successes`); `straight` (64/80) is expected to grasp 38.4."""


@pytest.mark.slow
def test_the_shipped_grasp_policy_grasps_its_fixed_scenes():
    task = GraspTask()
    specs = task.specs(REGRESSION_SEEDS, argparse.Namespace(target=None, masks="segmenter"))
    records, _ = run_episodes(task, str(SHIPPED), specs, workers=2, progress=False)
    assert [r["target"] for r in records].count("box") == len(REGRESSION_SEEDS) // 4  # by seed
    assert all(r["masks"] == "segmenter" for r in records)
    outcomes = {r["seed"]: r["success_attempt"] or r["failure"] for r in records}
    assert sum(r["success"] for r in records) >= REGRESSION_MIN_SUCCESSES, outcomes


def test_the_grasp_threshold_holds_at_the_shipped_rate_and_fails_the_straight_baseline():
    n = len(REGRESSION_SEEDS)
    assert REGRESSION_MIN_SUCCESSES == 39
    assert separates(n, REGRESSION_MIN_SUCCESSES, GRASP_STRAIGHT_RATE)
    fewer = n - 4  # one scene of each kind fewer: `straight` is expected to reach the threshold
    assert not separates(fewer, min_successes(fewer, GRASP_SHIPPED_RATE), GRASP_STRAIGHT_RATE)
