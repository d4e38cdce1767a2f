"""The grasp's look after the lift: the verdict from two masks, the carry motion, the retract
after a hand seen empty, and, in the physics, a neighbour closed on instead of the target."""

import argparse
import dataclasses

import numpy as np
import pytest
from helpers import fixed_grasp_motion

from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.grasp.attempts import RunGrasp
from rgb2dmp.diagrams.grasp.diagram import MakeGraspDiagram
from rgb2dmp.diagrams.grasp.motion import AttemptStart
from rgb2dmp.diagrams.grasp.options import GraspOptions, Retract
from rgb2dmp.diagrams.grasp.policies import grasp_weights, straight_grasp
from rgb2dmp.diagrams.grasp.robot_view import RobotView
from rgb2dmp.diagrams.grasp.target_finders import (
    OracleTargetFinder,
    RobotLabels,
    SegmenterTargetFinder,
)
from rgb2dmp.diagrams.grasp.task import GraspSpec
from rgb2dmp.diagrams.station.grippers import PAD_SETBACK
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.tasks import get_task
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.grasp_look import (
    hand_followed,
    look_verdict,
    mask_centroid,
    set_aside_spot,
)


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


def test_the_verdict_sees_a_target_left_where_the_pads_closed_and_nothing_else():
    closed, hand = np.array([0.10, 0.0]), np.array([0.0, 0.0])  # the hand carried 10 cm back

    def Verdict(followed, seen_xy, at_hand_xy=None):
        at_hand = seen_xy if at_hand_xy is None or seen_xy is None else at_hand_xy
        return look_verdict(followed, 0.5, at_hand, seen_xy, hand, closed)

    assert Verdict(0.9, None) is True  # followed the hand: held
    assert Verdict(0.1, [0.14, 0.03]) is False  # stayed where the pads closed
    # Not visible in one image (no share), seen in the second where the pads closed: left.
    assert Verdict(None, [0.14, 0.03]) is False
    # A mask at the hand's height by the hand (a held target barely moved in the image, or a
    # tall one whose ray meets the table away from it) does not tell.
    assert Verdict(0.1, [0.02, 0.01]) is None
    assert Verdict(None, [0.08, 0.0], at_hand_xy=[0.03, 0.0]) is None
    # Neither at the hand nor where the pads closed: another object taken for the target.
    assert Verdict(0.0, [0.10, 0.30]) is None
    assert Verdict(0.0, None) is None


@pytest.mark.parametrize(
    "field, value",
    [("look_fraction", 0.0), ("look_fraction", 1.5), ("look_shift", -0.1), ("look_duration", 0)],
)
def test_look_options_are_checked(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(GraspOptions(), **{field: value}).validate()


def test_the_episodes_look_unless_told_not_to():
    task = get_task("grasp").episodes
    parser = argparse.ArgumentParser()
    task.add_arguments(parser.add_argument_group())
    for argv, look in (([], True), (["--no-look"], False)):
        args = parser.parse_args(argv)
        assert {s.look for s in task.specs(range(4), args)} == {look}
        assert task.settings(args)["look"] is look
    with pytest.raises(InputError, match="look must be true or false"):
        GraspSpec(0, "mug", look="no").validate()


def _At(motion, context, t):
    context.SetTime(t)
    X = motion.GetOutputPort("X_WT").Eval(context)
    return X.translation(), float(motion.GetOutputPort("width_commanded").Eval(context)[0])


def test_the_look_carries_the_lifted_hand_back_along_its_approach():
    motion, context, _, o = fixed_grasp_motion()
    lifted = np.array([0.1, 0.0, 0.72 + o.grasp_height + o.lift_height])
    p, width = _At(motion, context, o.end_time(0.0))
    np.testing.assert_allclose(p, lifted, atol=1e-12)
    p, width = _At(motion, context, o.look_end(0.0))
    back = -o.look_shift * np.array([np.cos(0.3), np.sin(0.3), 0.0])
    np.testing.assert_allclose(p, lifted + back, atol=1e-12)
    assert width == 0.0  # still closed


def test_a_hand_seen_without_the_target_sets_what_it_holds_aside_and_goes_home():
    motion, context, home, o = fixed_grasp_motion()
    pads = np.array([-0.05, 0.25])
    motion.SetAttempt(context, AttemptStart(0.0, Retract.LOOK, pads))
    spot = pads + PAD_SETBACK * np.array([np.cos(0.3), np.sin(0.3)])  # where the tool frame goes
    lifted = np.array([0.1, 0.0, 0.72 + o.grasp_height + o.lift_height])
    looked = lifted - o.look_shift * np.array([np.cos(0.3), np.sin(0.3), 0.0])
    high = 0.72 + o.grasp_height + o.aside_height
    t_seen = o.look_end(0.0)
    p, width = _At(motion, context, t_seen + o.lift_duration)  # risen above the clutter
    np.testing.assert_allclose(p, [*looked[:2], high], atol=1e-12)
    assert width == 0.0
    p, width = _At(motion, context, t_seen + o.lift_duration + o.aside_duration)  # over the spot
    np.testing.assert_allclose(p, [*spot, high], atol=1e-12)
    assert width == 0.0
    p, width = _At(motion, context, o.release_time(0.0, Retract.LOOK))  # down, still closed
    place = np.array([*spot, 0.72 + o.place_height])
    np.testing.assert_allclose(p, place, atol=1e-12)
    assert width == 0.0
    p, width = _At(motion, context, o.release_time(0.0, Retract.LOOK) + o.open_duration)
    np.testing.assert_allclose(p, place, atol=1e-12)
    assert width == pytest.approx(0.106)  # let go over the spot
    # Straight up first (the approach played backwards), then home.
    p, _ = _At(motion, context, o.release_time(0.0, Retract.LOOK) + o.open_duration + 0.1)
    np.testing.assert_allclose(p[:2], spot, atol=1e-12)
    assert p[2] > place[2]
    p, _ = _At(motion, context, o.retreat_end(0.0, Retract.LOOK))
    np.testing.assert_allclose(p, home.translation(), atol=1e-9)
    assert o.retreat_end(0.0, Retract.LOOK) == pytest.approx(
        t_seen
        + o.lift_duration
        + o.aside_duration
        + o.place_duration
        + o.open_duration
        + o.approach_duration
    )
    with pytest.raises(ValueError, match="retract"):
        AttemptStart(0.0, "dropped")
    with pytest.raises(ValueError, match="aside_xy goes with Retract.LOOK only"):
        AttemptStart(0.0, Retract.LOOK)
    with pytest.raises(ValueError, match="aside_xy goes with Retract.LOOK only"):
        AttemptStart(0.0, Retract.EMPTY, spot)
    with pytest.raises(ValueError, match="aside_xy must be 2 finite"):
        AttemptStart(0.0, Retract.LOOK, [np.nan, 0.0])
    with pytest.raises(ValueError, match="an AttemptStart"):
        motion.SetAttempt(context, 0.0)


# A camera 1 m above a table at z = 0, looking straight down: camera z (forward) is world -z,
# camera x world +x, camera y world -y.
_X_WC = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
)
_K = (500.0, 500.0, 320.0, 240.0)  # 640 x 480: the view spans +-0.64 x +-0.48 m of the table
_AREA = ((-0.4, 0.4), (-0.4, 0.4))


def _Spot(occupied, target=(0.0, 0.0), hand=(0.0, 0.0), base=(-0.6, 0.0), **kwargs):
    return set_aside_spot(occupied, _K, _X_WC, 0.0, _AREA, target, hand, base, **kwargs)


def _TablePixel(x, y):
    return int(round(320 + 500 * x)), int(round(240 - 500 * y))  # image y down: world -y


def test_the_spot_is_free_away_from_the_target_and_beside_the_approach():
    occupied = np.zeros((480, 640), bool)
    spot = _Spot(occupied)
    assert np.linalg.norm(spot) >= 0.18  # away from the target at the origin
    assert np.linalg.norm(spot - [-0.6, 0.0]) <= 0.70
    # Not in the sector from the target towards the base (world -x), nearest the hand.
    assert np.degrees(np.arccos(-spot[0] / np.linalg.norm(spot))) >= 60.0
    assert np.linalg.norm(spot) < 0.2
    # An object on that spot (its pixels taken): the next free spot, clear of it by 5 cm.
    u, v = _TablePixel(*spot)
    occupied[v - 20 : v + 21, u - 20 : u + 21] = True
    other = _Spot(occupied)
    assert other is not None and np.max(np.abs(other - spot)) >= 0.05 + 0.04 - 1e-9


def test_no_spot_when_the_table_is_taken_or_out_of_reach():
    assert _Spot(np.ones((480, 640), bool)) is None
    assert _Spot(np.zeros((480, 640), bool), base=(-3.0, 0.0)) is None
    # Out of the image counts as taken: a view of the middle 0.2 m only leaves nothing free.
    small = (500.0, 500.0, 50.0, 50.0)
    assert (
        set_aside_spot(
            np.zeros((100, 100), bool), small, _X_WC, 0.0, _AREA, (0, 0), (0, 0), (-0.6, 0.0)
        )
        is None
    )
    with pytest.raises(ValueError, match=r"occupied must be \(H, W\)"):
        _Spot(np.zeros((4, 4, 3), bool))
    with pytest.raises(ValueError, match="hand_xy must be 2 finite"):
        _Spot(np.zeros((480, 640), bool), hand=(np.inf, 0.0))


class _Segmenter:
    """A segmenter stand-in that keeps what it was asked."""

    def __init__(self):
        self.asked = []

    def look(self, rgb, kind, ignore=None):
        self.asked.append((rgb, kind, ignore))
        return rgb[:, :, 0] > 0, ignore


def test_the_finders_read_the_cameras_current_image():
    scenario = load_scenario("clutter", overrides="scene_seed: 1")
    grasp = MakeGraspDiagram(scenario, FixedWeightsPolicy(np.zeros((3, 10))))
    context = grasp.CreateContext()
    info = grasp.station.info
    oracle = OracleTargetFinder(grasp)(context)
    label = grasp.diagram.GetOutputPort("camera.label_image").Eval(context).data[:, :, 0]
    body = info.plant.GetBodyByName(info.scene.target_name, info.scene_instance)
    assert oracle.target.sum() > 500 and np.array_equal(oracle.target, label == int(body.index()))
    # Taken: every object's pixels (the target's among them), not the table's.
    objects = [
        int(info.plant.GetBodyByName(o.name, info.scene_instance).index())
        for o in info.scene.objects
    ]
    assert np.array_equal(
        oracle.occupied & ~np.isin(label, RobotLabels(grasp)), np.isin(label, objects)
    )
    assert (oracle.target <= oracle.occupied).all() and 0.02 < oracle.occupied.mean() < 0.5
    segmenter = _Segmenter()
    seen = SegmenterTargetFinder(RobotView(grasp), segmenter)(context)
    ((rgb, kind, ignore),) = segmenter.asked
    image = grasp.diagram.GetOutputPort("camera.rgb_image").Eval(context).data[:, :, :3]
    assert kind == info.scene.target_kind == "box" and np.array_equal(rgb, image)
    assert np.array_equal(seen.occupied, ignore)


def test_the_shipped_look_ignores_the_robot_rendered_from_its_own_model():
    """The segmenter's finder ignores the robot's pixels from its own model at its measured
    joints: every pixel the label image shows of the robot, and beyond them only pixels where
    an object stands in front of it."""
    scenario = load_scenario("clutter", overrides="scene_seed: 1")
    grasp = MakeGraspDiagram(scenario, FixedWeightsPolicy(np.zeros((3, 10))))
    context = grasp.CreateContext()
    info = grasp.station.info
    finder = SegmenterTargetFinder(RobotView(grasp), _Segmenter())
    labels = grasp.diagram.GetOutputPort("camera.label_image")
    objects = [
        int(info.plant.GetBodyByName(o.name, info.scene_instance).index())
        for o in info.scene.objects
    ]
    plant_context = info.plant.GetMyMutableContextFromRoot(context)
    shown = []
    for q in (info.q_tool_home, scenario.tool_arm.q_seeds[0]):  # home; over the table's middle
        info.plant.SetPositions(plant_context, info.tool_arm, q)
        ignore = finder(context).occupied
        label = labels.Eval(context).data[:, :, 0]
        robot = np.isin(label, RobotLabels(grasp))
        assert (robot <= ignore).all()
        assert np.isin(label[ignore & ~robot], objects).all()
        shown.append((robot.sum(), ignore.sum()))
    (home, home_ignored), (over, over_ignored) = shown
    assert home == home_ignored == 0  # the tool waits out of view
    assert over > 5000 and over_ignored < 1.5 * over


@pytest.mark.slow
def test_a_neighbour_grasped_instead_is_seen_and_the_second_attempt_grasps_the_target():
    """Seed 1 (a box target): the first path is the straight grasp of object_4, a can 14 cm
    away; the fingers hold something, the look sees the target stay on the table, the hand sets
    the can down on free table away from the target, goes home, and the second attempt's
    straight path grasps the target."""
    scenario = load_scenario("clutter", overrides="scene_seed: 1")
    policy = FixedWeightsPolicy(np.zeros((3, 10)))
    grasp = MakeGraspDiagram(scenario, policy)
    info = grasp.station.info
    base_xy = scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2]

    def Weights(name):
        path, yaws = straight_grasp(dataclasses.replace(info.scene, target_name=name), base_xy)
        return grasp_weights(path, yaws, info.X_WC, info.camera_info)

    def Set(root, w):
        policy.SetWeights(policy.GetMyMutableContextFromRoot(root), w)

    plant = info.plant
    can = plant.GetBodyByName("object_4", info.scene_instance)
    can_before_second = []

    def Replan(root):
        can_before_second.append(plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(root), can))
        Set(root, Weights(info.scene.target_name))

    result = RunGrasp(
        grasp,
        configure=lambda root: Set(root, Weights("object_4")),
        replan=Replan,
        find_target=OracleTargetFinder(grasp),
    )
    first, second = result.attempts
    assert first.held and not first.success
    assert first.followed < 0.2 and first.seen_held is False
    # The can was set down on free table, away from the target, and stands there.
    spot = first.set_aside
    target_xy = info.scene.target.pose.translation()[:2]
    assert np.linalg.norm(spot - target_xy) >= 0.18
    (X_WO,) = can_before_second
    assert np.linalg.norm(X_WO.translation()[:2] - spot) < 0.02
    assert X_WO.rotation().col(2)[2] > np.cos(np.deg2rad(10.0))  # upright
    assert X_WO.translation()[2] == pytest.approx(info.scene.table_top_z, abs=0.005)
    assert second.t0 == pytest.approx(grasp.options.retreat_end(0.0, Retract.LOOK))
    assert second.held and result.success and result.success_attempt == 2
    assert second.followed is None  # the last attempt does not look
