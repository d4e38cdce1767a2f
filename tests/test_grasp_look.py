"""The grasp's look after the lift: the verdict from two masks, the carry motion, the retract
after a hand seen empty, and, in the physics, a neighbour closed on instead of the target."""

import argparse
import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from rgb2dmp.diagrams.episodes import TASKS
from rgb2dmp.diagrams.grasp import GraspMotion, GraspOptions, MakeGraspDiagram, RunGrasp
from rgb2dmp.diagrams.grasp_policies import GraspWeights, StraightGrasp
from rgb2dmp.diagrams.grasp_task import GraspSpec
from rgb2dmp.diagrams.policies import FixedWeightsPolicy
from rgb2dmp.diagrams.scenario import LoadScenario
from rgb2dmp.diagrams.target_finders import (
    OracleTargetFinder,
    RobotLabels,
    SegmenterTargetFinder,
)
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.grasp_geometry import planar_tool_rotation
from rgb2dmp.system.grasp_look import hand_followed, mask_centroid


def _Disc(centre_xy, radius=12, shape=(120, 160)):
    ys, xs = np.mgrid[: shape[0], : shape[1]]
    return (xs - centre_xy[0]) ** 2 + (ys - centre_xy[1]) ** 2 <= radius**2


def test_a_mask_that_moves_with_the_hand_follows_it_and_one_left_behind_does_not():
    shift = np.array([30.0, -10.0])
    before = _Disc((60, 60))
    carried = _Disc(np.array([60, 60]) + shift)
    assert hand_followed(before, carried, shift) == pytest.approx(1.0, abs=0.02)
    assert hand_followed(before, _Disc((61, 60)), shift) == pytest.approx(0.03, abs=0.02)
    # Moved across the hand's shift, not along it: not followed.
    assert abs(hand_followed(before, _Disc((63, 69)), shift)) < 0.02
    np.testing.assert_allclose(mask_centroid(before), [60, 60])


def test_the_look_cannot_tell_without_a_mask_or_a_hand_shift():
    mask = _Disc((60, 60))
    assert hand_followed(None, mask, [20, 0]) is None
    assert hand_followed(mask, np.zeros_like(mask), [20, 0]) is None
    assert hand_followed(mask, mask, [0.5, 0.5]) is None
    with pytest.raises(ValueError, match="hand_shift_px"):
        hand_followed(mask, mask, [np.nan, 1.0])
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        mask_centroid(np.zeros((4, 4, 3)))


@pytest.mark.parametrize(
    "field, value",
    [("look_fraction", 0.0), ("look_fraction", 1.5), ("look_shift", -0.1), ("look_duration", 0)],
)
def test_look_options_are_checked(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(GraspOptions(), **{field: value}).Validate()


def test_the_episodes_look_unless_told_not_to():
    task = TASKS["grasp"]
    parser = argparse.ArgumentParser()
    task.AddArguments(parser.add_argument_group())
    for argv, look in (([], True), (["--no-look"], False)):
        args = parser.parse_args(argv)
        assert {s.look for s in task.Specs(range(4), args)} == {look}
        assert task.Settings(args)["look"] is look
    with pytest.raises(InputError, match="look must be true or false"):
        GraspSpec(0, "mug", look="no").Validate()


def _Motion():
    options = GraspOptions()
    home = RigidTransform(RotationMatrix(planar_tool_rotation(0.0)), [-0.2, -0.2, 0.97])
    motion = GraspMotion(home, 0.72, options)
    context = motion.CreateDefaultContext()
    for name, value in {
        "p_W_path": [0.1, 0.0, 0.72],
        "yaw_path": [0.3],
        "p_W_reverse": [0.0, 0.05, 0.72],
        "yaw_reverse": [0.2],
        "p_W_start": [0.0, 0.05, 0.72],
        "yaw_start": [0.2],
    }.items():
        motion.GetInputPort(name).FixValue(context, value)
    return motion, context, home, options


def _At(motion, context, t):
    context.SetTime(t)
    X = motion.GetOutputPort("X_WT").Eval(context)
    return X.translation(), float(motion.GetOutputPort("width_commanded").Eval(context)[0])


def test_the_look_carries_the_lifted_hand_back_along_its_approach():
    motion, context, _, o = _Motion()
    lifted = np.array([0.1, 0.0, 0.72 + o.grasp_height + o.lift_height])
    p, width = _At(motion, context, o.EndTime(0.0))
    np.testing.assert_allclose(p, lifted, atol=1e-12)
    p, width = _At(motion, context, o.LookEnd(0.0))
    back = -o.look_shift * np.array([np.cos(0.3), np.sin(0.3), 0.0])
    np.testing.assert_allclose(p, lifted + back, atol=1e-12)
    assert width == 0.0  # still closed


def test_a_hand_seen_empty_goes_back_down_opens_and_retracts_home():
    motion, context, home, o = _Motion()
    motion.SetAttempt(context, 0.0, retract="look")
    p_end = np.array([0.1, 0.0, 0.72 + o.grasp_height])
    p, width = _At(motion, context, o.LookEnd(0.0) + o.look_duration)  # carried forward again
    np.testing.assert_allclose(p, p_end + [0, 0, o.lift_height], atol=1e-12)
    assert width == 0.0
    p, width = _At(motion, context, o.ReleaseTime(0.0, "look"))  # down at the path's end
    np.testing.assert_allclose(p, p_end, atol=1e-12)
    assert width == 0.0
    _, width = _At(motion, context, o.ReverseStart(0.0, "look"))
    assert width == pytest.approx(0.106)  # open before the reversed DMP
    reverse_start = motion.GetOutputPort("reverse_start_time").Eval(context)[0]
    assert reverse_start == pytest.approx(o.ReverseStart(0.0, "look"))
    p, _ = _At(motion, context, o.RetreatEnd(0.0, "look"))
    np.testing.assert_allclose(p, home.translation(), atol=1e-9)
    assert o.RetreatEnd(0.0, "look") - o.RetreatEnd(0.0, "empty") == pytest.approx(
        o.LookEnd(0.0) + o.look_duration + o.lift_duration - o.JudgeTime(0.0)
    )
    with pytest.raises(ValueError, match="retract"):
        motion.SetAttempt(context, 0.0, retract="dropped")


class _Segmenter:
    """A segmenter stand-in that keeps what it was asked."""

    def __init__(self):
        self.asked = []

    def target_mask(self, rgb, kind, ignore=None):
        self.asked.append((rgb, kind, ignore))
        return rgb[:, :, 0] > 0


def test_the_finders_read_the_cameras_current_image():
    scenario = LoadScenario("clutter", overrides="scene_seed: 1")
    grasp = MakeGraspDiagram(scenario, FixedWeightsPolicy(np.zeros((3, 10))))
    context = grasp.CreateContext()
    info = grasp.station.info
    oracle = OracleTargetFinder(grasp)(context)
    label = grasp.diagram.GetOutputPort("camera.label_image").Eval(context).data[:, :, 0]
    body = info.plant.GetBodyByName(info.scene.target_name, info.scene_instance)
    assert oracle.sum() > 500 and np.array_equal(oracle, label == int(body.index()))
    segmenter = _Segmenter()
    SegmenterTargetFinder(grasp, segmenter)(context)
    ((rgb, kind, ignore),) = segmenter.asked
    image = grasp.diagram.GetOutputPort("camera.rgb_image").Eval(context).data[:, :, :3]
    assert kind == info.scene.target_kind == "box" and np.array_equal(rgb, image)
    # The robot's own pixels are ignored, no object's.
    robot = np.isin(label, RobotLabels(grasp))
    assert np.array_equal(ignore, robot) and not (ignore & oracle).any()


@pytest.mark.slow
def test_a_neighbour_grasped_instead_is_seen_and_the_second_attempt_grasps_the_target():
    """Seed 1 (a box target): the first path is the straight grasp of object_4, a can 14 cm
    away; the fingers hold something, the look sees the target stay on the table, the hand puts
    the can down, retracts, and the second attempt's straight path grasps the target."""
    scenario = LoadScenario("clutter", overrides="scene_seed: 1")
    policy = FixedWeightsPolicy(np.zeros((3, 10)))
    grasp = MakeGraspDiagram(scenario, policy)
    info = grasp.station.info
    base_xy = scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2]

    def Weights(name):
        path, yaws = StraightGrasp(dataclasses.replace(info.scene, target_name=name), base_xy)
        return GraspWeights(path, yaws, info.X_WC, info.camera_info)

    def Set(root, w):
        policy.SetWeights(policy.GetMyMutableContextFromRoot(root), w)

    result = RunGrasp(
        grasp,
        configure=lambda root: Set(root, Weights("object_4")),
        replan=lambda root: Set(root, Weights(info.scene.target_name)),
        find_target=OracleTargetFinder(grasp),
    )
    first, second = result.attempts
    assert first.held and not first.success
    assert first.followed < 0.2 and first.seen_held is False
    assert second.t0 == pytest.approx(grasp.options.RetreatEnd(0.0, "look"))
    assert second.held and result.success and result.success_attempt == 2
    assert second.followed is None  # the last attempt does not look
