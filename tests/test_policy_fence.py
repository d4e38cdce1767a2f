"""The shipped policies and their controllers read only the robot's own sensors and model: a
label image, the plant's scene bodies and state and the scene's objects are the judges' alone
(`policy_fence.Fence` poisons them for everything else)."""

import numpy as np
import pytest
from conftest import CHECKPOINTS
from policy_fence import Fence, GroundTruthReadError

from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.grasp.checkpoint import load_grasp_checkpoint
from rgb2dmp.diagrams.grasp.diagram import MakeGraspDiagram
from rgb2dmp.diagrams.grasp.judge import GraspJudge
from rgb2dmp.diagrams.grasp.robot_view import RobotView
from rgb2dmp.diagrams.grasp.target_finders import OracleTargetFinder, SegmenterTargetFinder
from rgb2dmp.diagrams.grasp.task import GraspSpec, RunGraspSpec, episode_target_kind
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.unveil.task import RunUnveilSpec, UnveilSpec, load_unveil_policy

GRASP_SEED = 130006  # a validation scene whose first grasp holds the target: the robot looks
UNVEIL_SEED = 7000


def _FencedGrasp(monkeypatch):
    """(fence, grasp diagram of clutter scene 1, a context with the tool arm over the table):
    the fence up before the diagram is built, watching the context's label image."""
    fence = Fence(monkeypatch)
    scenario = load_scenario("clutter", overrides="scene_seed: 1")
    grasp = MakeGraspDiagram(scenario, FixedWeightsPolicy(np.zeros((3, 10))))
    context = grasp.CreateContext()
    info = grasp.station.info
    plant_context = info.plant.GetMyMutableContextFromRoot(context)
    info.plant.SetPositions(plant_context, info.tool_arm, scenario.tool_arm.q_seeds[0])
    fence.Watch(grasp, context)
    return fence, grasp, context


def test_the_fence_refuses_the_ground_truth_outside_the_judge(monkeypatch):
    fence, grasp, context = _FencedGrasp(monkeypatch)
    info = grasp.station.info
    plant, plant_context = info.plant, info.plant.GetMyContextFromRoot(context)
    with pytest.raises(GroundTruthReadError, match="label_image"):
        grasp.diagram.GetOutputPort("camera.label_image").Eval(context)
    with pytest.raises(GroundTruthReadError, match="'objects'"):
        OracleTargetFinder(grasp)
    with pytest.raises(GroundTruthReadError, match="'target_name'"):
        _ = info.scene.target_name
    body = plant.GetBodyByName("object_4", info.scene_instance)
    for read in (
        lambda: plant.EvalBodyPoseInWorld(plant_context, body),
        lambda: plant.GetFreeBodyPose(plant_context, body),
        lambda: body.EvalPoseInWorld(plant_context),
        lambda: body.body_frame().CalcPoseInWorld(plant_context),
        lambda: plant.GetPositions(plant_context),
        lambda: plant.GetPositions(plant_context, info.scene_instance),
        lambda: plant.get_contact_results_output_port().Eval(plant_context),
        lambda: grasp.station.diagram.GetOutputPort("plant.body_poses").Eval(
            grasp.station.diagram.GetMyContextFromRoot(context)
        ),
    ):
        with pytest.raises(GroundTruthReadError):
            read()
    fence.reads.clear()
    # A label image rendered past the ports (a cache evaluated from C++) is caught afterwards.
    sensor = grasp.station.diagram.GetSubsystemByName("camera")
    sensor.label_image_output_port().cache_entry().Eval(sensor.GetMyContextFromRoot(context))
    with pytest.raises(GroundTruthReadError, match="label image"):
        fence.Check()
    # The robot's own joints and the judge's reads stay open.
    plant.GetPositions(plant_context, info.tool_arm)
    judge = GraspJudge(info)
    assert judge.Pose(context).translation()[2] >= info.scene.table_top_z
    assert not judge.Squeezed(context)


def test_the_shipped_look_reads_only_the_robots_view(monkeypatch):
    fence, grasp, context = _FencedGrasp(monkeypatch)

    class Segmenter:
        def look(self, rgb, kind, ignore=None):
            self.ignore = ignore
            return None, ignore

    segmenter = Segmenter()
    SegmenterTargetFinder(RobotView(grasp), segmenter)(context)
    fence.Check()
    assert segmenter.ignore.sum() > 1000  # the arm over the table, found without the truth


@pytest.mark.slow
def test_the_shipped_grasp_policy_reads_no_ground_truth(monkeypatch):
    """The shipped checkpoint's episode, with its look after the held first grasp, under the
    fence; the judge alone reads the target's pose and contacts."""
    policy = load_grasp_checkpoint(CHECKPOINTS / "grasp_sim_resnet18")
    fence = Fence(monkeypatch)
    looks = []
    spec = GraspSpec(GRASP_SEED, episode_target_kind(GRASP_SEED, None))
    record, _ = RunGraspSpec(policy, spec, watch_look=lambda grasp, root: looks.append(root))
    fence.Check()
    assert len(looks) == 2 and record["attempts"][0]["seen_held"] is True
    assert record["success"]


@pytest.mark.slow
def test_the_shipped_unveil_policy_reads_no_ground_truth(monkeypatch):
    """The shipped side network's episode under the fence; the judge (the stem's visibility in
    the label images at the end) alone reads the label image."""
    policy = load_unveil_policy(CHECKPOINTS / "unveil_sim_side_net")
    fence = Fence(monkeypatch)
    record, _ = RunUnveilSpec(policy, UnveilSpec(UNVEIL_SEED))
    fence.Check()
    assert record["unoccluded_pixels"] > 0
