"""The station: scenario loading, arm reach (IK), differential-IK tracking, the camera, scenes."""

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from rgb2dmp.diagrams.grasp.scene import ClutterScene, make_clutter_scene
from rgb2dmp.diagrams.station.arm_models import END_EFFECTORS, SolveArmIk
from rgb2dmp.diagrams.station.camera import BodyLabel
from rgb2dmp.diagrams.station.control import PoseTrajectorySource, linear_pose_trajectory
from rgb2dmp.diagrams.station.scenario import (
    SCENARIOS_DIR,
    Scenario,
    dump_scenario,
    load_scenario,
)
from rgb2dmp.diagrams.station.station import InitializeStationContext, MakeStation, tool_pose
from rgb2dmp.diagrams.station.viewpoint import (
    SetViewpoint,
    SolveViewpoint,
    UnreachableViewpointError,
    plane_rotation,
    viewpoint_pose,
)
from rgb2dmp.diagrams.tasks import get_task, task_names
from rgb2dmp.diagrams.unveil.scene import VineSceneConfig
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.grasp_geometry import planar_tool_rotation


@pytest.fixture(scope="module")
def unveil():
    return MakeStation(load_scenario("unveil", overrides="scene_seed: 1"))


@pytest.fixture(scope="module")
def empty():
    return MakeStation(load_scenario("unveil", overrides="scene: false"))


@pytest.fixture(scope="module")
def clutter():
    return MakeStation(load_scenario("clutter"))


def _Simulate(station, trajectory, duration, sample_period=0.02, on_sample=None):
    """Runs a fresh `station` with `trajectory` on tool_arm.desired_pose.

    A station diagram can be embedded once only, so each call needs its own MakeStation.
    on_sample(t, context) is called every `sample_period` seconds.
    """
    builder = DiagramBuilder()
    inner = builder.AddSystem(station.diagram)
    source = builder.AddSystem(PoseTrajectorySource(trajectory))
    builder.Connect(source.get_output_port(), inner.GetInputPort("tool_arm.desired_pose"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    InitializeStationContext(station.info, context)
    t = 0.0
    while t < duration - 1e-9:
        t = min(duration, t + sample_period)
        simulator.AdvanceTo(t)
        if on_sample is not None:
            on_sample(t, context)
    return context


# --- scenario ---------------------------------------------------------------------------------


def test_scenario_files_load_with_their_tasks():
    unveil = load_scenario(SCENARIOS_DIR / "unveil.yaml")
    clutter = load_scenario("clutter")
    assert unveil.task == "unveil" and clutter.task == "grasp"
    assert unveil.plant_config.discrete_contact_approximation == "sap"
    assert unveil.camera.width == 640 and unveil.camera.height == 480
    assert unveil.camera.focal.x == unveil.camera.focal.y == 615.0
    assert unveil.viewpoint.distance == 0.68
    overridden = load_scenario(
        "unveil", overrides="{scene_seed: 7, scene_config: {num_bunches: [2, 2]}}"
    )
    assert overridden.scene_seed == 7 and overridden.scene_config.num_bunches == (2, 2)


@pytest.mark.parametrize(
    "text, key",
    [
        ("viewpoint: {distanc: 0.7}", "viewpoint.distanc"),
        ("camera: {width: wide}", "camera.width"),
        ("tool_arm: {kp: [1, 2, 3]}", "tool_arm.kp"),
        ("scene_config: {num_bunches: [0, 9]}", "scene_config.num_bunches"),
        ("scene_config: {leaves: 3}", "scene_config.leaves"),
        ("task: clutter", "task"),
        ("vine_scene: {background: white}", "vine_scene"),
        ("viewpoint: {distance: 1.5}", "viewpoint.distance"),
    ],
)
def test_malformed_scenario_yaml_names_file_and_key(tmp_path, text, key):
    path = tmp_path / "broken.yaml"
    path.write_text(text + "\n")
    with pytest.raises(InputError) as error:
        load_scenario(path)
    assert str(path) in str(error.value) and key in str(error.value)


def test_unparsable_yaml_names_the_file(tmp_path):
    path = tmp_path / "syntax.yaml"
    path.write_text("viewpoint: {distance: [0.7\n")
    with pytest.raises(InputError, match="syntax.yaml"):
        load_scenario(path)
    with pytest.raises(InputError, match="filename"):
        load_scenario(tmp_path / "missing.yaml")


def test_make_station_does_not_mutate_the_scenario(empty):
    scenario = load_scenario("unveil", overrides="scene: false")
    before = dump_scenario(scenario)
    MakeStation(scenario)
    assert dump_scenario(scenario) == before
    assert dump_scenario(load_scenario(data=before)) == before  # round trip
    assert empty.info.scenario is not scenario


# --- reach ------------------------------------------------------------------------------------


def test_camera_arm_reaches_sampled_viewpoints(empty):
    arm = empty.info.camera_arm_model
    seeds = empty.info.scenario.camera_arm.q_seeds
    rng = np.random.default_rng(3)
    for distance in (0.5, 0.68, 0.85, 1.0):
        yaw, pitch = rng.uniform(-15.0, 15.0, 2)
        q, X_WC = SolveViewpoint(arm, distance, yaw, pitch, q_seeds=seeds)
        X = arm.CalcPose(q)
        assert np.linalg.norm(X.translation() - X_WC.translation()) < 1e-3
        assert X.rotation().InvertAndCompose(X_WC.rotation()).ToAngleAxis().angle() < 2e-3
        np.testing.assert_allclose(
            np.linalg.norm(X.translation() - [0.0, 0.0, 1.0]), distance, atol=1e-3
        )


def test_tool_arm_reaches_sampled_poses_over_the_viewed_area(empty):
    """The tool faces into the plane (approach +x) anywhere in the 0.7 x 0.53 m view."""
    arm = empty.info.tool_arm_model
    R_WT = plane_rotation([-1.0, 0.0, 0.0])
    rng = np.random.default_rng(4)
    for _ in range(12):
        p = [rng.uniform(-0.12, 0.0), rng.uniform(-0.35, 0.35), rng.uniform(0.735, 1.265)]
        q = SolveArmIk(
            arm, RigidTransform(R_WT, p), [arm_seed for arm_seed in _ToolSeeds(empty)], "p"
        )
        X = arm.CalcPose(q)
        assert np.linalg.norm(X.translation() - p) < 1e-3
        np.testing.assert_allclose(X.rotation().col(2), [1.0, 0.0, 0.0], atol=2e-3)


def test_clutter_arms_reach_the_table_for_planar_grasps():
    """The camera looks down from above; the tool reaches the table's middle with the gripper
    horizontal at the grasp height, at yaws within +-70 degrees of the arm's direction, with its
    wrist above the approach axis."""
    station = MakeStation(load_scenario("clutter", overrides="scene: false"))
    info = station.info
    for distance in (0.5, 0.75, 1.0):
        q, X_WC = SolveViewpoint(
            info.camera_arm_model,
            distance,
            10.0,
            -10.0,
            info.p_WV,
            info.n_W,
            info.scenario.camera_arm.q_seeds,
        )
        assert (
            np.linalg.norm(info.camera_arm_model.CalcPose(q).translation() - X_WC.translation())
            < 1e-3
        )
    rng = np.random.default_rng(5)
    top = info.p_WV[2]
    arm = info.tool_arm_model
    for _ in range(10):
        p = [rng.uniform(-0.1, 0.2), rng.uniform(-0.15, 0.15), top + 0.042]
        yaw = rng.uniform(-np.deg2rad(70), np.deg2rad(70))
        R_WT = RotationMatrix(planar_tool_rotation(yaw))
        q = SolveArmIk(arm, RigidTransform(R_WT, p), info.scenario.tool_arm.q_seeds, "p")
        X = arm.CalcPose(q)
        assert np.linalg.norm(X.translation() - p) < 1e-3
        assert abs(X.rotation().col(2)[2]) < 2e-3  # the approach axis is horizontal
        wrist = arm.plant.GetBodyByName("wrist_2_link").EvalPoseInWorld(arm.context)
        assert wrist.translation()[2] > top + 0.08


def test_clutter_tool_waits_out_of_the_camera_view(clutter):
    info = clutter.info
    np.testing.assert_allclose(info.X_WT_home.rotation().matrix(), planar_tool_rotation(0.0))
    context = clutter.CreateContext()
    labels = clutter.diagram.GetOutputPort("camera.label_image").Eval(context).data[:, :, 0]
    tool = [
        int(b) for m in (info.tool_arm, info.tool_gripper) for b in info.plant.GetBodyIndices(m)
    ]
    assert not np.isin(labels, tool).any()


def _ToolSeeds(station):
    rng = np.random.default_rng(0)
    return list(station.info.scenario.tool_arm.q_seeds) + list(rng.uniform(-np.pi, np.pi, (8, 6)))


def test_unreachable_viewpoint_and_pose_raise_clear_errors(empty):
    arm = empty.info.camera_arm_model
    with pytest.raises(ValueError, match="distance"):
        SolveViewpoint(arm, 0.3, 0.0, 0.0)
    with pytest.raises(
        UnreachableViewpointError, match=r"viewpoint \(distance=1.0 m, yaw=0.0 deg, pitch=80"
    ):
        SolveViewpoint(arm, 1.0, 0.0, 80.0, p_WV=[1.5, 0.0, 1.0])
    with pytest.raises(ValueError, match="tool target is unreachable"):
        SolveArmIk(
            empty.info.tool_arm_model,
            RigidTransform(plane_rotation([-1, 0, 0]), [1.0, 0.0, 1.0]),
            _ToolSeeds(empty),
            "tool target",
        )
    with pytest.raises(InputError, match="viewpoint"):
        MakeStation(
            load_scenario(
                "unveil", overrides="{scene: false, viewpoint: {distance: 1.0, pitch_deg: 85}}"
            )
        )


@pytest.mark.parametrize(
    "overrides, field",
    [
        ("{scene: false, tool_home_offset: [0.3, 0.2, -2.0]}", "tool_home_offset"),
        ("{scene: false, camera: {X_PB: {base_frame: 'camera_mount::lens'}}}", "camera.X_PB"),
    ],
)
def test_refused_scenario_raises_input_error_naming_the_field(overrides, field):
    with pytest.raises(InputError, match=field):
        MakeStation(load_scenario("unveil", overrides=overrides))


# --- control ----------------------------------------------------------------------------------


def test_arms_hold_their_start_poses(empty):
    info = empty.info
    context = _Simulate(
        empty, linear_pose_trajectory(info.X_WT_home, [info.X_WT_home.translation()], [1.0]), 1.0
    )
    plant_context = info.plant.GetMyContextFromRoot(context)
    X_WC = info.camera_frame.CalcPoseInWorld(plant_context)
    assert np.linalg.norm(X_WC.translation() - info.X_WC.translation()) < 1e-3
    X_WT = info.tool_frame.CalcPoseInWorld(plant_context)
    assert np.linalg.norm(X_WT.translation() - info.X_WT_home.translation()) < 1e-3


def test_tool_arm_tracks_a_20cm_line_on_the_task_plane_within_5mm():
    empty = MakeStation(load_scenario("unveil", overrides="scene: false"))
    info = empty.info
    x = info.task_plane_point_W[0] - 0.05
    p0, p1 = np.array([x, 0.1, 1.0]), np.array([x, -0.1, 1.0])
    trajectory = linear_pose_trajectory(info.X_WT_home, [p0, p0, p1, p1], [1.5, 0.5, 2.0, 0.5])
    errors = []

    def Sample(t, context):
        if 2.0 <= t:
            p = info.tool_frame.CalcPoseInWorld(info.plant.GetMyContextFromRoot(context))
            p = p.translation()
            s = np.clip(np.dot(p - p0, p1 - p0) / 0.04, 0.0, 1.0)
            errors.append(np.linalg.norm(p - (p0 + s * (p1 - p0))))

    context = _Simulate(empty, trajectory, 4.5, on_sample=Sample)
    p_end = info.tool_frame.CalcPoseInWorld(info.plant.GetMyContextFromRoot(context))
    assert max(errors) < 0.005
    assert np.linalg.norm(p_end.translation() - p1) < 0.005


# --- camera -----------------------------------------------------------------------------------


def test_camera_intrinsics_and_pose(unveil):
    info = unveil.info
    camera = info.camera_info
    assert (camera.width(), camera.height()) == (640, 480)
    assert camera.focal_x() == camera.focal_y() == 615.0
    assert (camera.center_x(), camera.center_y()) == (319.5, 239.5)
    context = unveil.CreateContext()
    X_WC = unveil.diagram.GetOutputPort("camera.X_WC").Eval(context)
    np.testing.assert_allclose(X_WC.translation(), [-0.68, 0.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(X_WC.rotation().col(2), [1.0, 0.0, 0.0], atol=1e-3)  # optical axis
    np.testing.assert_allclose(X_WC.rotation().col(0), [0.0, -1.0, 0.0], atol=1e-3)  # image x
    np.testing.assert_allclose(
        viewpoint_pose(0.68, 0, 0, [0, 0, 1], [-1, 0, 0]).translation(), [-0.68, 0, 1]
    )


def test_set_viewpoint_moves_the_camera_without_rebuilding():
    station = MakeStation(load_scenario("unveil", overrides="scene: false"))
    context = station.CreateContext()
    X_WC = SetViewpoint(station.info, context, 0.9, yaw_deg=10.0, pitch_deg=-5.0)
    measured = station.diagram.GetOutputPort("camera.X_WC").Eval(context)
    assert np.linalg.norm(measured.translation() - X_WC.translation()) < 1e-3
    station.diagram.GetInputPort("tool_arm.desired_pose").FixValue(
        context, AbstractValue.Make(tool_pose(station.info, station.info.X_WT_home.translation()))
    )
    Simulator(station.diagram, context).AdvanceTo(0.5)  # the arm holds the new viewpoint
    measured = station.diagram.GetOutputPort("camera.X_WC").Eval(context)
    assert np.linalg.norm(measured.translation() - X_WC.translation()) < 1e-3


def test_same_seed_same_image_and_labels_mark_stems_and_leaves(unveil):
    context = unveil.CreateContext()
    rgb = unveil.diagram.GetOutputPort("camera.rgb_image").Eval(context).data.copy()
    again = MakeStation(load_scenario("unveil", overrides="scene_seed: 1"))
    rgb_again = again.diagram.GetOutputPort("camera.rgb_image").Eval(again.CreateContext()).data
    np.testing.assert_array_equal(rgb, rgb_again)
    other = MakeStation(load_scenario("unveil", overrides="scene_seed: 2"))
    rgb_other = other.diagram.GetOutputPort("camera.rgb_image").Eval(other.CreateContext()).data
    assert np.abs(rgb.astype(int) - rgb_other.astype(int)).mean() > 1.0

    info = unveil.info
    labels = unveil.diagram.GetOutputPort("camera.label_image").Eval(context).data[:, :, 0]
    plant = info.plant
    leaf_labels = [
        BodyLabel(plant, plant.GetBodyByName(leaf.body_name, info.scene_instance))
        for leaf in info.scene.leaves
    ]
    stem_labels = [
        BodyLabel(plant, plant.GetBodyByName(stem.body_name, info.scene_instance))
        for stem in info.scene.stems
    ]
    assert sum(np.count_nonzero(labels == label) for label in leaf_labels) > 1000
    assert any(np.count_nonzero(labels == label) > 0 for label in stem_labels)
    depth = unveil.diagram.GetOutputPort("camera.depth_image").Eval(context).data
    assert 0.5 < np.median(depth[np.isfinite(depth)]) < 0.75  # the vine, ~0.68 m away


@pytest.mark.slow
def test_pushed_leaf_moves_and_springs_back():
    """The gripper sweeps through the leaves in the task plane and withdraws."""
    unveil = MakeStation(load_scenario("unveil", overrides="scene_seed: 1"))
    info = unveil.info
    plant, scene = info.plant, info.scene
    leaf = scene.leaves[0]
    joint = plant.GetJointByName(leaf.joint_name, info.scene_instance)
    hinge = np.asarray(leaf.hinge_W)
    x = info.task_plane_point_W[0]
    z = hinge[2] - 0.6 * leaf.length
    start = [x - 0.12, hinge[1] + 0.12, z]
    trajectory = linear_pose_trajectory(
        info.X_WT_home,
        [
            start,
            [x, hinge[1] + 0.12, z],
            [x, hinge[1] - 0.12, z],
            [x - 0.15, hinge[1] - 0.12, z],
            info.X_WT_home.translation(),
        ],
        [1.2, 0.5, 1.0, 0.5, 1.0],
    )
    angles = []
    context = _Simulate(
        unveil,
        trajectory,
        6.5,
        on_sample=lambda t, c: angles.append(joint.get_angle(plant.GetMyContextFromRoot(c))),
    )
    assert max(np.abs(angles)) > 0.2  # pushed aside
    assert abs(joint.get_angle(plant.GetMyContextFromRoot(context))) < 0.05  # back near rest


# --- clutter and meshcat ----------------------------------------------------------------------


def test_every_task_has_a_station_layout_and_its_scene_config_in_the_scenario():
    for name in task_names():
        layout = get_task(name).layout
        assert layout.gripper in END_EFFECTORS
        assert isinstance(
            load_scenario(data=f"task: {name}").scene_config, layout.scene_config_type
        )
        assert isinstance(Scenario(task=name).scene_config, layout.scene_config_type)


def test_a_task_override_gives_the_new_task_its_own_scene_config():
    """The unveil file's scene config (background: white) does not follow a switch to "grasp";
    a scene_config in the same override applies to the new task's type."""
    grasp = load_scenario("unveil", overrides="{task: grasp, scene_config: {table_top_z: 0.7}}")
    assert grasp.scene_config == replace(
        get_task("grasp").layout.scene_config_type(), table_top_z=0.7
    )
    with pytest.raises(InputError, match="scene_config.background"):
        load_scenario("clutter", overrides="scene_config: {background: white}")


def test_the_station_s_renderer_module_brings_torch_before_anything_can_render():
    """torch imported after a VTK render segfaults (DEVELOPERS.md, Pitfalls): the module that
    adds the station's renderer imports torch and torchvision, and every other module that
    makes a VTK renderer imports that module, so a process has them before its first render."""
    code = (
        "import sys\n"
        "from rgb2dmp.diagrams.station.camera import AddCamera\n"
        "print(sorted(m for m in ('torch', 'torchvision') if m in sys.modules))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "['torch', 'torchvision']"
    root = Path(__file__).resolve().parents[1]
    renderers = [
        path
        for folder in ("system", "learned", "diagrams")
        for path in sorted((root / folder).rglob("*.py"))
        if "MakeRenderEngineVtk(" in path.read_text()
    ]
    camera = root / "diagrams" / "station" / "camera.py"
    assert camera in renderers
    for path in renderers:
        assert path == camera or "from rgb2dmp.diagrams.station.camera import" in (
            path.read_text()
        ), f"{path} makes a VTK renderer without importing rgb2dmp.diagrams.station.camera"


def test_make_station_refuses_a_scene_config_of_another_task():
    scenario = replace(
        load_scenario("clutter", overrides="scene: false"), scene_config=VineSceneConfig()
    )
    with pytest.raises(InputError, match="scene_config must be a ClutterSceneConfig"):
        MakeStation(scenario)


def test_clutter_layout_builds_the_table_scene_with_the_rg2_gripper(clutter):
    """The seam the grasp task builds on: the scenario's table scene, the tool arm with the
    RG2-like gripper, the camera above the table top's centre."""
    info = clutter.info
    expected = make_clutter_scene(info.scenario.scene_seed, info.scenario.scene_config)
    assert isinstance(info.scene, ClutterScene) and info.scene.sdf == expected.sdf
    plant = info.plant
    assert plant.GetModelInstanceName(info.scene_instance) == expected.model_name
    for item in expected.objects:
        assert plant.HasBodyNamed(item.name, info.scene_instance)
    assert plant.num_positions(info.tool_gripper) == 2  # the two fingers
    np.testing.assert_array_equal(info.p_WV, expected.task_plane_point_W)
    np.testing.assert_array_equal(info.n_W, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(info.X_WC.translation(), info.p_WV + [0, 0, 0.68], atol=1e-9)


def test_clutter_station_looks_down_and_closes_the_gripper(clutter):
    station = clutter
    info = station.info
    np.testing.assert_allclose(info.X_WC.rotation().col(2), [0.0, 0.0, -1.0], atol=1e-3)
    context = station.CreateContext()
    station.diagram.GetInputPort("tool_arm.desired_pose").FixValue(
        context, AbstractValue.Make(info.X_WT_home)
    )
    station.diagram.GetInputPort("tool_gripper.width_commanded").FixValue(context, [0.02])
    simulator = Simulator(station.diagram, context)
    simulator.AdvanceTo(0.5)
    fingers = station.diagram.GetOutputPort("tool_gripper.state_estimated").Eval(context)[:2]
    np.testing.assert_allclose(fingers, 0.01, atol=2e-3)
    width = station.diagram.GetOutputPort("tool_gripper.width_measured").Eval(context)
    np.testing.assert_allclose(width, fingers.sum())


def test_meshcat_recording_saves_self_contained_html(tmp_path):
    meshcat = Meshcat()
    station = MakeStation(load_scenario("unveil", overrides="scene: false"), meshcat)
    info = station.info
    meshcat.StartRecording()
    trajectory = linear_pose_trajectory(info.X_WT_home, [[-0.1, 0.0, 1.0]], [0.5])
    _Simulate(station, trajectory, 0.5, sample_period=0.5)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    html = meshcat.StaticHtml()
    (tmp_path / "run.html").write_text(html)
    assert "<html" in html.lower() and len(html) > 10_000


def test_scenario_defaults_are_fresh():
    a, b = Scenario(), Scenario()
    a.tool_arm.kp[0] = 1.0
    assert b.tool_arm.kp[0] != 1.0
