"""The grasp task: yaw geometry, 3-DoF weights, the grasp motion, the task's seam, the physics."""

import argparse

import numpy as np
import pytest
from helpers import fixed_grasp_motion
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator

from rgb2dmp.diagrams.episodes.fixed_weights_policy import (
    FixedWeightsPolicy,
    weights_from_pixel_path,
)
from rgb2dmp.diagrams.episodes.seeds import (
    DENSE_EVAL_SEEDS,
    EVAL_LARGE_SEEDS,
    GRASP_DEMO_SEEDS,
    GRASP_EVAL_SEEDS,
    GRASP_TEST_SEEDS,
    GRASP_VALIDATION_SEEDS,
    SIM_DEMO_SEEDS,
    UNSEEN_EVAL_SEEDS,
)
from rgb2dmp.diagrams.grasp.attempts import RunGrasp
from rgb2dmp.diagrams.grasp.diagram import MakeGraspDiagram
from rgb2dmp.diagrams.grasp.motion import AttemptStart
from rgb2dmp.diagrams.grasp.options import GraspOptions, Retract
from rgb2dmp.diagrams.grasp.policies import grasp_weights, plan_grasp, straight_grasp
from rgb2dmp.diagrams.grasp.scene import TARGET_KINDS
from rgb2dmp.diagrams.grasp.task import GraspSpec, RunGraspSpec, episode_target_kind
from rgb2dmp.diagrams.station.grippers import GRIPPER_OPEN_WIDTH
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.tasks import get_task
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.grasp_geometry import (
    image_yaw_to_world,
    planar_tool_rotation,
    world_yaw_to_image,
)


@pytest.mark.parametrize("pitch_deg", [0.0, 20.0])
def test_image_yaw_maps_to_the_world_direction_and_back(pitch_deg):
    down = RollPitchYaw(np.pi, 0.0, np.pi / 2).ToRotationMatrix()
    R_WC = (RollPitchYaw(np.deg2rad(pitch_deg), 0, 0).ToRotationMatrix() @ down).matrix()
    yaw_C = np.linspace(-4.0, 4.0, 81)
    yaw_W = image_yaw_to_world(yaw_C, R_WC)
    # The world direction is the image direction rotated into the world, on the table plane.
    d = R_WC[:2, :2] @ np.stack([np.cos(yaw_C), np.sin(yaw_C)])
    np.testing.assert_allclose(np.cos(yaw_W) * d[1] - np.sin(yaw_W) * d[0], 0.0, atol=1e-12)
    assert np.all(np.cos(yaw_W) * d[0] + np.sin(yaw_W) * d[1] > 0)
    assert np.all(np.abs(np.diff(yaw_W)) < 0.3)  # continuous along a continuous yaw
    np.testing.assert_allclose(world_yaw_to_image(yaw_W, R_WC), yaw_C, atol=1e-12)


def test_planar_tool_rotation_is_horizontal_along_the_yaw():
    R = planar_tool_rotation(0.7)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], [np.cos(0.7), np.sin(0.7), 0.0])
    assert R[2, 1] == 0.0  # the fingers close in the horizontal plane


def test_weights_from_a_pixel_path_with_yaw_reproduce_it():
    s = np.linspace(0, 1, 60)
    path = np.column_stack([100 + 300 * s, 200 + 40 * np.sin(3 * s), 0.5 + 1.5 * s])
    w = weights_from_pixel_path(path, (640, 480))
    assert w.shape == (3, 10)
    decoded = decode(w, s).T * [640, 480, 2 * np.pi]
    assert np.abs(decoded - path).max(axis=0) == pytest.approx([0, 0, 0], abs=1.0)


def _At(motion, context, t):
    context.SetTime(t)
    X = motion.GetOutputPort("X_WT").Eval(context)
    return X, float(motion.GetOutputPort("width_commanded").Eval(context)[0])


def test_grasp_motion_waits_approaches_follows_closes_and_lifts():
    motion, context, home, o = fixed_grasp_motion()
    X, width = _At(motion, context, 0.1)
    assert X.IsExactlyEqualTo(home) and width > 0.1
    X, _ = _At(motion, context, o.follow_start(0.0) - 1e-6)  # at the path's start
    np.testing.assert_allclose(X.translation(), [0.0, 0.05, 0.72 + o.grasp_height], atol=1e-6)
    np.testing.assert_allclose(X.rotation().matrix(), planar_tool_rotation(0.2), atol=1e-6)
    X, _ = _At(motion, context, o.follow_start(0.0) + 0.1)  # following the DMP's point
    np.testing.assert_allclose(X.translation(), [0.1, 0.0, 0.72 + o.grasp_height])
    np.testing.assert_allclose(X.rotation().col(2), [np.cos(0.3), np.sin(0.3), 0.0])
    _, width = _At(motion, context, o.close_start(0.0) + o.close_duration / 2)
    assert width == pytest.approx(0.053)
    X, width = _At(motion, context, o.end_time(0.0))
    assert width == 0.0
    assert X.translation()[2] == pytest.approx(0.72 + o.grasp_height + o.lift_height)
    np.testing.assert_allclose(motion.GetOutputPort("follow_start_time").Eval(context), 2.7)


def test_grasp_fingers_stay_nearly_closed_on_the_way_in_and_open_near_the_paths_end():
    motion, context, _, o = fixed_grasp_motion()
    far, near = o.widen_distances
    t_follow = o.follow_start(0.0) + 0.1  # the DMP's point is (0.1, 0, 0.72)
    for remaining, width in (
        (0.25, o.approach_width),
        (far, o.approach_width),
        ((far + near) / 2, (o.approach_width + GRIPPER_OPEN_WIDTH) / 2),
        (near, GRIPPER_OPEN_WIDTH),
        (0.02, GRIPPER_OPEN_WIDTH),
    ):
        motion.GetInputPort("p_W_end").FixValue(context, [0.1, remaining, 0.72])
        assert _At(motion, context, t_follow)[1] == pytest.approx(width)
    # At home and coming down to a far start: nearly closed too. Closing ramps from open.
    motion.GetInputPort("p_W_end").FixValue(context, [0.1, 0.25, 0.72])
    assert _At(motion, context, 0.1)[1] == pytest.approx(o.approach_width)
    assert _At(motion, context, o.close_start(0.0) + o.close_duration / 2)[1] == pytest.approx(
        GRIPPER_OPEN_WIDTH / 2
    )
    with pytest.raises(ValueError, match="approach_width"):
        GraspOptions(approach_width=0.2).validate()
    with pytest.raises(ValueError, match="widen_distances"):
        GraspOptions(widen_distances=(0.1, 0.12)).validate()


def test_grasp_motion_retracts_along_the_reversed_dmp_and_goes_home():
    motion, context, home, o = fixed_grasp_motion()
    motion.SetAttempt(context, AttemptStart(0.0, Retract.EMPTY))
    _, width = _At(motion, context, o.reverse_start(0.0))
    assert width == pytest.approx(0.106)  # open again
    X, _ = _At(motion, context, o.reverse_start(0.0) + 0.1)
    np.testing.assert_allclose(X.translation(), [0.0, 0.05, 0.72 + o.grasp_height])
    X, _ = _At(motion, context, o.retreat_end(0.0))
    np.testing.assert_allclose(X.translation(), home.translation(), atol=1e-9)
    motion.SetAttempt(context, AttemptStart(o.retreat_end(0.0)))
    np.testing.assert_allclose(
        motion.GetOutputPort("follow_start_time").Eval(context), o.follow_start(o.retreat_end(0.0))
    )


def test_make_grasp_diagram_refuses_bad_input():
    with pytest.raises(ValueError, match="'grasp' task"):
        MakeGraspDiagram(load_scenario("unveil"), FixedWeightsPolicy(np.zeros((3, 10))))
    with pytest.raises(ValueError, match="3 x K"):
        MakeGraspDiagram(load_scenario("clutter"), FixedWeightsPolicy(np.zeros((2, 10))))
    with pytest.raises(ValueError, match="max_attempts"):
        GraspOptions(max_attempts=3).validate()


def test_grasp_task_kinds_by_seed_and_refused_input():
    task = get_task("grasp").episodes
    specs = task.specs(range(0, 8), argparse.Namespace(target=None))
    assert [s.target for s in specs] == list(TARGET_KINDS) * 2
    assert {s.target for s in task.specs(range(3), argparse.Namespace(target="can"))} == {"can"}
    with pytest.raises(InputError, match="mug"):
        episode_target_kind(0, "teapot")
    with pytest.raises(InputError, match="straight"):
        task.check_policy("some/checkpoint", range(1))
    with pytest.raises(InputError, match="seed"):
        GraspSpec(-1, "can").validate()


def test_grasp_task_summary_counts_attempts_and_kinds():
    records = [
        {"seed": 0, "target": "mug", "success": True, "success_attempt": 1, "failure": None},
        {"seed": 1, "target": "can", "success": True, "success_attempt": 2, "failure": None},
        {
            "seed": 2,
            "target": "box",
            "success": False,
            "success_attempt": None,
            "failure": "empty grasp",
        },
    ]
    for r in records:
        r["timing"] = dict.fromkeys(
            ("build", "capture", "perception", "simulation", "rendering", "total"), 1.0
        )
    extras = get_task("grasp").episodes.summary_extras(records)
    assert extras["successes_first_attempt"] == 1 and extras["successes_second_attempt"] == 1
    assert extras["per_kind"]["box"] == {"n": 1, "successes": 0}
    assert extras["failures"] == {"empty grasp": 1}


def test_grasp_seed_ranges_are_disjoint_from_each_other_and_from_unveil():
    ranges = [GRASP_DEMO_SEEDS, GRASP_VALIDATION_SEEDS, GRASP_TEST_SEEDS, GRASP_EVAL_SEEDS]
    ranges += [DENSE_EVAL_SEEDS, UNSEEN_EVAL_SEEDS]
    assert len(GRASP_EVAL_SEEDS) == 80 and len(DENSE_EVAL_SEEDS) == 80
    assert len(UNSEEN_EVAL_SEEDS) == 40 and UNSEEN_EVAL_SEEDS.start % 4 == 0  # 10 per kind
    seen: set[int] = set()
    for r in [*ranges, *SIM_DEMO_SEEDS, EVAL_LARGE_SEEDS]:
        assert not seen & set(r)
        seen |= set(r)


def _StraightGrasp(seed):
    scenario = load_scenario("clutter", overrides=f"scene_seed: {seed}")
    policy = FixedWeightsPolicy(np.zeros((3, 10)))
    grasp = MakeGraspDiagram(scenario, policy)
    info = grasp.station.info
    base_xy = scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2]
    weights = plan_grasp("straight", info.scene, base_xy, info.X_WC, info.camera_info)
    return grasp, policy, weights


@pytest.mark.slow
def test_grasped_object_lifted_10cm_slips_under_5mm():
    """Measured (seed 1, a 0.08 x 0.05 m box): grasped and lifted; slip 0.7 mm."""
    grasp, policy, weights = _StraightGrasp(1)
    result = RunGrasp(
        grasp,
        configure=lambda root: policy.SetWeights(policy.GetMyMutableContextFromRoot(root), weights),
    )
    attempt = result.attempts[0]
    assert attempt.held and result.success and result.success_attempt == 1
    assert result.target_height >= 0.09
    assert attempt.slip < 0.005


@pytest.mark.slow
def test_reversed_dmp_returns_the_gripper_to_its_start():
    grasp, policy, weights = _StraightGrasp(1)
    o = grasp.options
    context = grasp.CreateContext()
    policy.SetWeights(policy.GetMyMutableContextFromRoot(context), weights)
    motion_context = grasp.motion.GetMyMutableContextFromRoot(context)
    grasp.motion.SetAttempt(motion_context, AttemptStart(0.0, Retract.EMPTY))
    simulator = Simulator(grasp.diagram, context)
    tool = grasp.diagram.GetOutputPort("tool_arm.X_WT")
    simulator.AdvanceTo(o.follow_start(0.0))
    # The path's start at the grasp height, as commanded (the tool still lags it here).
    p_start = (
        grasp.motion.GetOutputPort("X_WT")
        .Eval(grasp.motion.GetMyContextFromRoot(context))
        .translation()
        .copy()
    )
    simulator.AdvanceTo(o.reverse_start(0.0) + o.tau + o.settle_duration)
    p_back = tool.Eval(context).translation()
    assert np.linalg.norm(p_back - p_start) < 0.005


@pytest.mark.slow
def test_an_empty_first_grasp_retracts_and_the_second_attempt_grasps():
    """The first path stops 12 cm short of the target (the fingers close on nothing); the robot
    judges the grasp empty from its finger opening, runs the DMP reversed, goes home and takes
    a new image, and grasps with the straight path on the second attempt."""
    grasp, policy, weights = _StraightGrasp(1)
    info = grasp.station.info
    base_xy = load_scenario("clutter").tool_arm.X_WB.GetDeterministicValue().translation()[:2]
    path, yaws = straight_grasp(info.scene, base_xy)
    short = path - 0.12 * np.column_stack([np.cos(yaws), np.sin(yaws), np.zeros_like(yaws)])
    missing = grasp_weights(short, yaws, info.X_WC, info.camera_info)

    def Set(root, w):
        policy.SetWeights(policy.GetMyMutableContextFromRoot(root), w)

    result = RunGrasp(
        grasp, configure=lambda root: Set(root, missing), replan=lambda root: Set(root, weights)
    )
    first, second = result.attempts
    assert not first.held and first.width_closed < grasp.options.empty_width
    assert second.t0 == pytest.approx(grasp.options.retreat_end(0.0))
    np.testing.assert_allclose(second.weights, weights)
    assert second.held and result.success and result.success_attempt == 2


@pytest.mark.slow
def test_nearly_closed_fingers_push_a_neighbour_aside_that_open_ones_take_into_the_jaws():
    """Measured (demo scene 120017, a can; the demonstrator's path, one attempt): with the
    fingers open all the way in, they close at 58.5 mm and the can is not held after the lift
    (a neighbour the path met ends between them); nearly closed on the way in, they push it
    aside and close on the can (55.8 mm)."""
    spec = GraspSpec(120017, episode_target_kind(120017, None), look=False)
    open_all_the_way = GraspOptions(max_attempts=1, approach_width=GRIPPER_OPEN_WIDTH)
    _, before = RunGraspSpec("demonstrator", spec, options=open_all_the_way)
    _, after = RunGraspSpec("demonstrator", spec, options=GraspOptions(max_attempts=1))
    assert before.attempts[0].held and not before.success
    assert after.attempts[0].held and after.success
