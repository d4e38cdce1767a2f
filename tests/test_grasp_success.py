"""Closed-loop grasp success of the shipped grasp policy on fixed new scenes (the full tier):
the segmenter finds the target, the 4-channel Resnet-DMP predicts the push-and-grasp, the
station executes it, looks after the lift, sets a neighbour grasped instead aside, and tries a
second time after that or an empty grasp."""

from __future__ import annotations

import argparse

import pytest
from conftest import CHECKPOINTS

from rgb2dmp.diagrams.episode_runner import RunEpisodes
from rgb2dmp.diagrams.grasp_task import GraspTask
from rgb2dmp.diagrams.seeds import GRASP_TEST_SEEDS

SHIPPED = CHECKPOINTS / "grasp_sim_resnet18"
REGRESSION_SEEDS = range(GRASP_TEST_SEEDS.start, GRASP_TEST_SEEDS.start + 12)
"""Three scenes of each target kind that no model was trained or chosen on."""
REGRESSION_MIN_SUCCESSES = 11
"""Measured on a 2-core AMD EPYC: `rgb2dmp episodes --task grasp --policy
learned/checkpoints/grasp_sim_resnet18 --seeds 130200:130212 --workers 2` grasps 11 of the 12
(3 at the second attempt; the box of 130210 toppled), with the fingers nearly closed on the way
in (`GraspOptions.approach_width`). Open all the way in, it grasped 10 on a 2-core AMX Xeon
(learned/checkpoints/README.md)."""


@pytest.mark.slow
def test_the_shipped_grasp_policy_grasps_its_fixed_scenes():
    task = GraspTask()
    specs = task.Specs(REGRESSION_SEEDS, argparse.Namespace(target=None, masks="segmenter"))
    records, _ = RunEpisodes(task, str(SHIPPED), specs, workers=2, progress=False)
    assert [r["target"] for r in records].count("box") == 3  # kinds by seed
    assert all(r["masks"] == "segmenter" for r in records)
    outcomes = {r["seed"]: r["success_attempt"] or r["failure"] for r in records}
    assert sum(r["success"] for r in records) >= REGRESSION_MIN_SUCCESSES, outcomes
