"""The unveil episode diagram: latch, policy, DMP, projection, approach/follow, station."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from rgb2dmp.diagrams.episodes.fixed_weights_policy import (
    FixedWeightsPolicy,
    weights_from_pixel_path,
)
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.unveil.episode import (
    MakeUnveilDiagram,
    RunUnveil,
    RunUnveilEpisode,
    UnveilOptions,
)
from rgb2dmp.learned.checkpoint import build_model, model_config
from rgb2dmp.learned.perception import DmpPerception, network_input
from rgb2dmp.system.dmp_path import kernel_matrix
from rgb2dmp.system.pinhole import project_pixel_to_plane
from rgb2dmp.system.viewpoint import view_features


def _Scenario(seed: int = 3):
    return load_scenario("unveil", overrides=f"{{scene_seed: {seed}}}")


def _FreeSpacePath() -> np.ndarray:
    """A curve across the top of the image, above the branch, where nothing is in contact."""
    s = np.linspace(0.0, 1.0, 100)[:, None]
    p0, pc, p1 = np.array([230.0, 70.0]), np.array([330.0, 90.0]), np.array([420.0, 45.0])
    return (1 - s) ** 2 * p0 + 2 * s * (1 - s) * pc + s**2 * p1


class CountingPolicy(FixedWeightsPolicy):
    """Fixed weights that count how often they are computed."""

    def __init__(self, weights):
        super().__init__(weights)
        self.calls = 0

    def _CalcWeights(self, context, output) -> None:
        self.calls += 1
        super()._CalcWeights(context, output)


@pytest.mark.slow
def test_tool_follows_the_projected_path_within_a_few_mm(tmp_path):
    weights = weights_from_pixel_path(_FreeSpacePath())
    policy = CountingPolicy(weights)
    html = tmp_path / "episode.html"
    result = RunUnveilEpisode(_Scenario(), policy, record_html=html)
    options = UnveilOptions()

    # The policy ran once: the image is latched, its weights cached downstream.
    assert policy.calls == 1
    np.testing.assert_allclose(result.weights, weights)
    # The path in pixels is W phi(s) scaled to the image.
    np.testing.assert_allclose(result.path_px[0], _FreeSpacePath()[0], atol=2.0)
    np.testing.assert_allclose(result.path_px[-1], _FreeSpacePath()[-1], atol=2.0)

    # Time-aligned tracking: the tool at time t against the DMP's point at t, projected.
    t = result.tool_path_t
    assert t[0] >= options.follow_start_time and t[-1] > options.follow_start_time + options.tau
    s = np.clip((t - options.follow_start_time) / options.tau, 0.0, 1.0)
    desired_px = (weights @ kernel_matrix(s, weights.shape[1])).T * [640.0, 480.0]
    plane_point = np.array([-0.05 + options.insertion_depth, 0.0, 1.0])
    desired_W = project_pixel_to_plane(
        desired_px, 615.0, 615.0, 319.5, 239.5, result.X_WC, plane_point, [-1.0, 0.0, 0.0]
    )
    error = np.linalg.norm(result.tool_path_W - desired_W, axis=1)
    assert error.max() < 0.005, f"max tracking error {error.max() * 1000:.1f} mm"
    assert error[-1] < 0.001
    # The world path ends where the tool ends, on the tool's plane.
    np.testing.assert_allclose(result.path_W[:, 0], plane_point[0], atol=1e-9)
    np.testing.assert_allclose(result.tool_path_W[-1], result.path_W[-1], atol=0.001)

    # The captured image is the scene before the motion; the tool stays out of view there.
    assert result.image_before.shape == result.image_after.shape == (480, 640, 3)
    assert result.image_before.dtype == np.uint8
    assert not np.array_equal(result.image_before, result.image_after)  # the gripper came in
    # A path above the branch touches no leaf: the stem stays hidden.
    assert not result.success and result.visible_stem_fraction < 0.4
    timing = result.timing
    assert timing.simulated == pytest.approx(options.end_time)
    assert timing.total >= timing.simulation + timing.capture + timing.rendering
    assert result.record_html == str(html) and html.stat().st_size > 10_000


@pytest.mark.slow
def test_one_diagram_runs_many_episodes_with_new_weights():
    policy = FixedWeightsPolicy(weights_from_pixel_path(_FreeSpacePath()))
    unveil = MakeUnveilDiagram(_Scenario(), policy)
    assert unveil.n_kernels == 10
    shifted = weights_from_pixel_path(_FreeSpacePath() + [0.0, 20.0])

    def configure(root):
        policy.SetWeights(policy.GetMyMutableContextFromRoot(root), shifted)

    result = RunUnveil(unveil, configure=configure)
    np.testing.assert_allclose(result.weights, shifted)
    np.testing.assert_allclose(result.path_px[0], _FreeSpacePath()[0] + [0.0, 20.0], atol=2.0)
    with pytest.raises(ValueError, match="shape"):
        policy.SetWeights(policy.GetMyMutableContextFromRoot(unveil.CreateContext()), shifted.T)


def test_a_fresh_context_starts_the_differential_ik_at_the_tool_arms_positions():
    unveil = MakeUnveilDiagram(_Scenario(), FixedWeightsPolicy(np.zeros((2, 10))))
    info, context = unveil.station.info, unveil.CreateContext()
    q = info.plant.GetPositions(info.plant.GetMyContextFromRoot(context), info.tool_arm)
    ik = info.diff_ik.get_output_port().Eval(info.diff_ik.GetMyContextFromRoot(context))
    assert np.any(q != 0.0)
    np.testing.assert_allclose(ik, q)


class _BadPolicy(LeafSystem):
    def __init__(self, weights_size: int, with_image: bool = True):
        super().__init__()
        if with_image:
            self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self.DeclareVectorOutputPort(
            "weights", weights_size, lambda context, output: output.SetZero()
        )


def test_bad_policies_are_refused_with_clear_errors():
    scenario = _Scenario()
    with pytest.raises(ValueError, match="size 7.*2 x K"):
        MakeUnveilDiagram(scenario, _BadPolicy(7))
    with pytest.raises(ValueError, match="size 2.*2 x K"):
        MakeUnveilDiagram(scenario, _BadPolicy(2))
    with pytest.raises(ValueError, match="color_image"):
        MakeUnveilDiagram(scenario, _BadPolicy(20, with_image=False))

    class DeclaresTen(_BadPolicy):
        n_kernels = 10

    with pytest.raises(ValueError, match="n_kernels = 10"):
        MakeUnveilDiagram(scenario, DeclaresTen(24))
    with pytest.raises(ValueError, match="LeafSystem"):
        MakeUnveilDiagram(scenario, np.zeros(20))
    with pytest.raises(ValueError, match="shape"):
        FixedWeightsPolicy(np.zeros(20))
    with pytest.raises(ValueError, match="unveil"):
        MakeUnveilDiagram(load_scenario("clutter"), FixedWeightsPolicy(np.zeros((2, 10))))
    with pytest.raises(ValueError, match="approach_start"):
        MakeUnveilDiagram(
            scenario,
            FixedWeightsPolicy(np.zeros((2, 10))),
            options=UnveilOptions(capture_time=1.0, approach_start=0.5),
        )
    with pytest.raises(ValueError, match="tau"):
        UnveilOptions(tau=0.0).validate()
    unveil = MakeUnveilDiagram(scenario, FixedWeightsPolicy(np.full((2, 10), 0.5)))
    with pytest.raises(ValueError, match="meshcat"):
        RunUnveil(unveil, record_html="x.html")
    # A path that does not go anywhere: refused before the tool moves.
    with pytest.raises(ValueError, match="under 1.0 px apart"):
        RunUnveil(unveil)


def _FreeSpaceNetwork(**kwargs):
    """(model, config, W): a Resnet-DMP whose head ignores the features and outputs the
    free-space path W: a known answer."""
    config = model_config("resnet18_dmp", input_size=64, **kwargs)
    torch.manual_seed(0)
    model = build_model(config)
    weights = weights_from_pixel_path(_FreeSpacePath())
    with torch.no_grad():
        model.head.weight.zero_()
    model.set_output_bias(torch.as_tensor(weights))
    return model, config, weights


@pytest.mark.slow
def test_resnet_perception_plugs_in_and_runs_once_per_episode():
    model, config, weights = _FreeSpaceNetwork()
    perception = DmpPerception(model.eval(), config, threads=1)
    result = RunUnveilEpisode(_Scenario(), perception)
    assert perception.num_network_evaluations == 1
    np.testing.assert_allclose(result.weights, weights, atol=1e-5)
    assert result.tool_path_W.shape[0] > 100
    np.testing.assert_allclose(result.tool_path_W[-1], result.path_W[-1], atol=0.001)


@pytest.mark.slow
def test_a_view_conditioned_network_gets_the_captured_camera_pose_and_the_task_plane():
    model, config, weights = _FreeSpaceNetwork(n_view_features=3)
    with torch.no_grad():
        model.view_head.init_other_as_mirror(model.head)  # the free-space path, mirrored
        model.view_head.side[2].bias.fill_(50.0)  # always the left one
    perception = DmpPerception(model.eval(), config, threads=1)
    scenario = _Scenario()
    unveil = MakeUnveilDiagram(scenario, perception)
    result = RunUnveil(unveil)
    info = unveil.station.info
    camera = info.camera_info
    intrinsics = (camera.focal_x(), camera.focal_y(), camera.center_x(), camera.center_y())
    size = (camera.width(), camera.height())
    plane = (info.task_plane_point_W, info.task_plane_normal_W)
    view = view_features(result.X_WC, intrinsics, size, *plane)
    with torch.no_grad():
        x = network_input(result.image_before, config)
        direct = model(x, torch.tensor(view, dtype=torch.float32)[None])[0].numpy()
    np.testing.assert_allclose(result.weights, direct, atol=1e-6)
    mirrored = weights.copy()
    mirrored[0] = 2 * (weights[0] @ kernel_matrix(np.zeros(1), 10)[:, 0]) - weights[0]
    np.testing.assert_allclose(result.weights, mirrored, atol=1e-5)
