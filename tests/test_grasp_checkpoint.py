"""A grasp checkpoint as the grasp task's policy: its folder (network + segmenter), the
perception in the grasp diagram with the segmenter's or the oracle's mask, "target not found"
as an outcome, and the refusals of `rgb2dmp episodes --task grasp --policy CKPT`."""

import shutil

import numpy as np
import pytest
import torch
from helpers import PROVENANCE, untrained_checkpoint
from pydrake.systems.analysis import Simulator

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.grasp.attempts import RunGrasp
from rgb2dmp.diagrams.grasp.checkpoint import SEGMENTER_FOLDER, load_grasp_checkpoint
from rgb2dmp.diagrams.grasp.diagram import MakeGraspDiagram
from rgb2dmp.diagrams.grasp.task import GraspSpec, GraspTask, RunGraspSpec, grasp_scenario
from rgb2dmp.learned.segmenter import unet_segmenter
from rgb2dmp.learned.segmenter_checkpoint import save_segmenter
from rgb2dmp.system.errors import InputError

SEED = 130007  # a validation scene


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """An untrained grasp checkpoint folder with an untrained segmenter inside."""
    folder = untrained_checkpoint(
        tmp_path_factory.mktemp("ckpt") / "grasp", n_dofs=3, in_channels=4
    )
    torch.manual_seed(0)
    segmenter = unet_segmenter(stem=8, widths=(8, 16, 16, 16))
    save_segmenter(folder / SEGMENTER_FOLDER, segmenter, (240, 320), dict(PROVENANCE))
    return folder


class _Masks:
    """A segmenter stand-in: the given mask (None: nothing found)."""

    def __init__(self, mask):
        self.mask, self.calls = mask, 0

    def target_mask(self, rgb, kind, ignore=None):
        self.calls += 1
        return self.mask


def _Captured(grasp):
    """(a context just after the camera latches sampled the first image, the label image
    they sampled)."""
    context = grasp.CreateContext()
    label = grasp.diagram.GetOutputPort("camera.label_image").Eval(context)
    label = np.array(label.data[:, :, 0])
    Simulator(grasp.diagram, context).AdvanceTo(grasp.station.info.plant.time_step())
    return context, label


def test_the_oracle_mask_is_the_targets_pixels_of_the_label_image(checkpoint):
    policy = load_grasp_checkpoint(checkpoint)
    scenario = grasp_scenario(GraspSpec(SEED, "can", "oracle"))
    system = policy.Perception("oracle")
    grasp = MakeGraspDiagram(scenario, system)
    context, label = _Captured(grasp)
    weights = grasp.diagram.GetOutputPort("policy.weights").Eval(context)
    assert np.all(np.isfinite(weights))
    info = grasp.station.info
    body = info.plant.GetBodyByName(info.scene.target_name, info.scene_instance)
    expected = label == int(body.index())
    assert expected.sum() > 500
    assert np.array_equal(system.last_mask, expected)
    assert len(grasp.latches) == 2  # the image's and the mask's, relatched for a 2nd attempt


def test_a_target_the_segmenter_cannot_find_is_an_outcome(checkpoint):
    policy = load_grasp_checkpoint(checkpoint)
    policy.segmenter = _Masks(None)
    record, result = RunGraspSpec(policy, GraspSpec(SEED, "can"))
    assert not record["success"] and record["failure"] == "target not found"
    assert record["attempts"] == [] and result.attempts == []
    assert policy.segmenter.calls == 1
    assert record["masks"] == "segmenter"


def test_the_segmenters_mask_reaches_the_network(checkpoint):
    policy = load_grasp_checkpoint(checkpoint)
    mask = np.zeros((480, 640), bool)
    mask[200:260, 300:360] = True
    policy.segmenter = _Masks(mask)
    scenario = grasp_scenario(GraspSpec(SEED, "can"))
    system = policy.Perception("segmenter")
    grasp = MakeGraspDiagram(scenario, system)
    assert len(grasp.latches) == 1
    context, _ = _Captured(grasp)
    grasp.diagram.GetOutputPort("policy.weights").Eval(context)
    assert np.array_equal(system.last_mask, mask)
    assert system.GetInputPort("target_kind").Eval(system.GetMyContextFromRoot(context)) == "can"


def test_a_checkpoint_needs_its_segmenter_and_fresh_scenes(checkpoint, tmp_path, capsys):
    task = GraspTask()
    assert task.check_policy(str(checkpoint), range(130300, 130310)) == []
    with pytest.raises(InputError, match="overlaps the grasp demo or segmentation"):
        task.check_policy(str(checkpoint), range(120000, 120002))
    with pytest.raises(InputError, match="overlaps"):
        task.check_policy(str(checkpoint), range(100010, 100011))
    bare = tmp_path / "bare"
    shutil.copytree(checkpoint, bare, ignore=shutil.ignore_patterns(SEGMENTER_FOLDER))
    with pytest.raises(InputError, match="no segmenter checkpoint in segmenter/"):
        load_grasp_checkpoint(bare)
    unveil = untrained_checkpoint(tmp_path / "unveil")
    (unveil / SEGMENTER_FOLDER).mkdir()
    with pytest.raises(InputError):
        load_grasp_checkpoint(unveil)
    with pytest.raises(InputError, match="masks must be one of"):
        load_grasp_checkpoint(checkpoint).Perception("label")
    code = cli.main(
        [
            "episodes",
            "--task",
            "grasp",
            "--policy",
            str(checkpoint),
            "--seeds",
            "130300:130301",
            "--masks",
            "gt",
        ]
    )
    assert code == 2 and "--masks must be one of" in capsys.readouterr().err
    code = cli.main(
        ["episodes", "--task", "grasp", "--policy", "nowhere", "--seeds", "130300:130301"]
    )
    assert code == 2 and "or a grasp checkpoint folder" in capsys.readouterr().err


def test_run_grasp_reads_target_found_before_every_attempt(checkpoint):
    """With no target found on the first image nothing moves: the episode ends at once."""
    policy = load_grasp_checkpoint(checkpoint)
    policy.segmenter = _Masks(None)
    grasp = MakeGraspDiagram(grasp_scenario(GraspSpec(SEED, "can")), policy.Perception())
    result = RunGrasp(grasp)
    assert result.failure == "target not found"
    assert result.timing.simulated < 0.01
