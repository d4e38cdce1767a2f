"""ClearViewSide: the mirrored path, the robot self-model's coverage, the choice in a diagram."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from rgb2dmp.diagrams.clear_view import MAX_COVERAGE, ClearViewSide, MirrorWeights
from rgb2dmp.diagrams.episodes import EpisodeScenario, EpisodeSpec
from rgb2dmp.diagrams.policies import FixedWeightsPolicy, WeightsFromPixelPath
from rgb2dmp.diagrams.station import MakeStation
from rgb2dmp.diagrams.success import LabelImageArray
from rgb2dmp.diagrams.unveil import MakeUnveilDiagram, RunUnveil, UnveilOptions
from rgb2dmp.system.dmp import kernel_matrix

# The shipped sim Resnet-DMP's weights on busy scene 6016 (session 3's success table): the
# path ends right of its start and the tool arm's wrist, holding it there, hides the stem.
WEIGHTS_6016 = np.array(
    [
        [0.424085, 0.457504, 0.412213, 0.509068, 0.430974],
        [0.490632, 0.46061, 0.483457, 0.473, 0.52368],
        [0.415147, 0.454867, 0.478074, 0.443623, 0.46509],
        [0.474862, 0.454221, 0.389221, 0.451998, 0.339696],
    ]
).reshape(2, 10)


def _ClearView(info) -> ClearViewSide:
    n = np.asarray(info.scene.task_plane_normal_W, dtype=float)
    return ClearViewSide(
        info.tool_arm_model,
        info.q_tool_home,
        info.camera_info,
        info.scene.task_plane_point_W,
        n / np.linalg.norm(n),
        n_kernels=10,
    )


@pytest.fixture(scope="module")
def busy_6016():
    return MakeStation(EpisodeScenario(EpisodeSpec(6016, background="busy")))


def test_mirror_weights_mirror_the_path_about_its_start_column():
    rng = np.random.default_rng(0)
    w = rng.uniform(0.2, 0.8, size=(2, 10))
    m = MirrorWeights(w)
    phi = kernel_matrix(np.linspace(0.0, 1.0, 50), 10)
    x, y = w @ phi
    xm, ym = m @ phi
    np.testing.assert_allclose(xm, 2 * x[0] - x, atol=1e-12)
    np.testing.assert_allclose(ym, y, atol=1e-12)
    np.testing.assert_allclose(MirrorWeights(m), w, atol=1e-12)
    with pytest.raises(ValueError, match=r"shape \(2, K\)"):
        MirrorWeights(np.zeros((3, 10)))
    bad = w.copy()
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        MirrorWeights(bad)


def test_self_model_render_matches_the_station_camera(busy_6016):
    """The self-model draws the tool arm where the station's camera sees it."""
    station = busy_6016
    info = station.info
    clear_view = _ClearView(info)
    context = station.CreateContext()
    q, _ = clear_view.EndConfiguration(WEIGHTS_6016, info.X_WC)
    info.plant.SetPositions(info.plant.GetMyMutableContextFromRoot(context), info.tool_arm, q)
    label = LabelImageArray(station.diagram.GetOutputPort("camera.label_image").Eval(context))
    tool_bodies = [
        int(b) for m in (info.tool_arm, info.tool_gripper) for b in info.plant.GetBodyIndices(m)
    ]
    seen = np.isin(label, tool_bodies)
    drawn = np.isin(clear_view.RenderLabel(q, info.X_WC), clear_view.robot_labels)
    assert seen.sum() > 5000  # the arm is in view
    # Only where the scene (leaves, branch) hides the arm may the station see less of it.
    assert np.count_nonzero(seen & ~drawn) < 0.01 * seen.sum()
    assert np.count_nonzero(seen & drawn) / np.count_nonzero(drawn) > 0.9


def test_mirrors_when_the_arm_would_hide_the_stem_and_the_episode_then_succeeds(busy_6016):
    info = busy_6016.info
    clear_view = _ClearView(info)
    coverage = clear_view.Coverage(WEIGHTS_6016, info.X_WC)
    mirror_coverage = clear_view.Coverage(MirrorWeights(WEIGHTS_6016), info.X_WC)
    assert coverage > MAX_COVERAGE > mirror_coverage  # measured: 1.0 and 0.044

    # In its own diagram (no station): constant weights and camera pose in, the mirror out.
    builder = DiagramBuilder()
    system = builder.AddSystem(_ClearView(info))
    weights = builder.AddSystem(ConstantVectorSource(WEIGHTS_6016.reshape(-1)))
    pose = builder.AddSystem(ConstantValueSource(Value[RigidTransform](info.X_WC)))
    builder.Connect(weights.get_output_port(), system.GetInputPort("weights"))
    builder.Connect(pose.get_output_port(), system.GetInputPort("X_WC"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    sub = system.GetMyContextFromRoot(context)
    np.testing.assert_allclose(
        system.GetOutputPort("weights").Eval(sub), MirrorWeights(WEIGHTS_6016).reshape(-1)
    )
    np.testing.assert_allclose(
        system.GetOutputPort("decision").Eval(sub), [1.0, coverage, mirror_coverage]
    )

    # The episode: measured 0.0 with the network's path, 0.91 with its mirror.
    scenario = EpisodeScenario(EpisodeSpec(6016, background="busy"))
    plain = RunUnveil(MakeUnveilDiagram(scenario, FixedWeightsPolicy(WEIGHTS_6016)))
    assert not plain.success and not plain.mirrored and plain.coverage is None
    unveil = MakeUnveilDiagram(
        scenario, FixedWeightsPolicy(WEIGHTS_6016), options=UnveilOptions(clear_view=True)
    )
    guarded = RunUnveil(unveil)
    assert guarded.mirrored and guarded.success
    np.testing.assert_allclose(guarded.policy_weights, WEIGHTS_6016)
    np.testing.assert_allclose(guarded.weights, MirrorWeights(WEIGHTS_6016))
    assert guarded.coverage == pytest.approx((coverage, mirror_coverage))


def test_keeps_a_clear_path_and_an_unreachable_end_counts_as_hidden(busy_6016):
    info = busy_6016.info
    clear_view = _ClearView(info)
    s = np.linspace(0.0, 1.0, 50)[:, None]
    # A short sweep far left of the arm, above the branch: nothing of the arm near its start.
    clear = WeightsFromPixelPath(np.array([120.0, 60.0]) + s * [-60.0, -20.0])
    assert clear_view.Coverage(clear, info.X_WC) <= MAX_COVERAGE
    # An end far outside the image projects metres away on the plane: no IK solution.
    far = WeightsFromPixelPath(np.array([320.0, 240.0]) + s * [-4000.0, 0.0])
    assert clear_view.Coverage(far, info.X_WC) == np.inf


def test_bad_arguments_are_named(busy_6016):
    info = busy_6016.info
    args = (info.tool_arm_model, info.q_tool_home, info.camera_info, info.p_WV, info.n_W)
    with pytest.raises(ValueError, match="q_seed"):
        ClearViewSide(info.tool_arm_model, np.zeros(5), *args[2:], n_kernels=10)
    with pytest.raises(ValueError, match="plane_normal_W"):
        ClearViewSide(*args[:4], np.zeros(3), n_kernels=10)
    with pytest.raises(ValueError, match="up_W"):
        ClearViewSide(*args, n_kernels=10, up_W=info.n_W)
