"""The vine and clutter scenes: parsing, determinism, labels, occlusion, springy leaves, clutter.

Each test builds its own small MultibodyPlant + SceneGraph (SAP, 2 ms step), a RenderEngineVtk
camera at the default viewpoint of DEVELOPERS.md and, where needed, a PD-driven prismatic
pusher; nothing here depends on the station.
"""

from __future__ import annotations

import dataclasses
import hashlib

import cv2
import numpy as np
import pytest
from pydrake.geometry import (
    Box,
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    ProximityProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    ForceElementIndex,
    PdControllerGains,
    PrismaticJoint,
    RevoluteSpring,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.systems.sensors import CameraInfo, RgbdSensor
from pydrake.trajectories import PiecewisePolynomial

from rgb2dmp.diagrams.grasp.scene import (
    TARGET_KINDS,
    AddClutterScene,
    ClutterSceneConfig,
    make_clutter_scene,
)
from rgb2dmp.diagrams.unveil import vine_parts
from rgb2dmp.diagrams.unveil.backgrounds import (
    COMMITTED_TEXTURE_SEEDS,
    committed_texture_path,
    make_busy_texture,
    make_shapes_texture,
    make_texture,
    texture_path,
)
from rgb2dmp.diagrams.unveil.scene import AddVineScene, VineSceneConfig, make_vine_scene

TIME_STEP = 0.002


def _camera_pose() -> RigidTransform:
    """Default viewpoint: (-0.68, 0, 1.0), optical axis +x, image x = -y, image y = -z."""
    R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    return RigidTransform(R_WC, [-0.68, 0.0, 1.0])


def _build(sdf: str, *, camera: bool = False, pusher: dict | None = None):
    """Plant + SceneGraph with the model welded at identity, an optional camera and pusher.

    Args:
        sdf: SDFormat text of one model with a root link ``base``.
        camera: Add a 640x480 RgbdSensor (fx = fy = 615 px) at the default viewpoint.
        pusher: None, or {"p_WO": (3,), "axis": (3,), "times": (k,), "q": (k,)}: a 3 x 3 x 4 cm
            box on a prismatic joint through p_WO along axis, PD-driven through the waypoints.

    Returns:
        dict with diagram, plant, scene_graph, model, and camera / pusher handles.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=TIME_STEP, discrete_contact_approximation="sap"), builder
    )
    model = Parser(plant).AddModelsFromString(sdf, "sdf")[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", model))
    assert plant.GetModelInstanceName(model) in ("vine", "clutter")
    out = {"plant": plant, "scene_graph": scene_graph, "model": model}
    if pusher is not None:
        inst = plant.AddModelInstance("pusher")
        body = plant.AddRigidBody(
            "pusher", inst, SpatialInertia(0.5, np.zeros(3), UnitInertia.SolidBox(0.03, 0.03, 0.04))
        )
        props = ProximityProperties()
        props.AddProperty("material", "coulomb_friction", CoulombFriction(0.5, 0.5))
        plant.RegisterCollisionGeometry(
            body, RigidTransform(), Box(0.03, 0.03, 0.04), "pusher", props
        )
        plant.RegisterVisualGeometry(
            body, RigidTransform(), Box(0.03, 0.03, 0.04), "pusher", np.array([0.2, 0.2, 0.8, 1.0])
        )
        axis = np.asarray(pusher["axis"], float)
        rail = plant.AddFrame(
            FixedOffsetFrame(
                "pusher_rail",
                plant.world_frame(),
                RigidTransform(np.asarray(pusher["p_WO"], float)),
            )
        )
        joint = plant.AddJoint(
            PrismaticJoint("pusher_slide", rail, body.body_frame(), axis / np.linalg.norm(axis))
        )
        plant.GetMutableJointByName("pusher_slide").set_default_translation(pusher["q"][0])
        actuator = plant.AddJointActuator("pusher_motor", joint)
        actuator.set_controller_gains(PdControllerGains(p=2000.0, d=80.0))
        out["pusher_instance"] = inst
        out["pusher_joint"] = joint
    plant.Finalize()
    if camera:
        scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
        core = RenderCameraCore(
            "vtk",
            CameraInfo(640, 480, 615.0, 615.0, 319.5, 239.5),
            ClippingRange(0.01, 5.0),
            RigidTransform(),
        )
        sensor = builder.AddSystem(
            RgbdSensor(
                plant.GetBodyFrameIdOrThrow(plant.world_body().index()),
                _camera_pose(),
                ColorRenderCamera(core, False),
                DepthRenderCamera(core, DepthRange(0.01, 5.0)),
            )
        )
        builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
        out["camera"] = sensor
    if pusher is not None:
        times = np.asarray(pusher["times"], float)
        q = np.asarray(pusher["q"], float).reshape(1, -1)
        traj = PiecewisePolynomial.CubicShapePreserving(times, q, zero_end_point_derivatives=True)
        source = builder.AddSystem(TrajectorySource(traj, output_derivative_order=1))
        builder.Connect(
            source.get_output_port(), plant.get_desired_state_input_port(out["pusher_instance"])
        )
    out["diagram"] = builder.Build()
    return out


def _render(sim: dict, context=None):
    """(rgb (480, 640, 3) uint8, label (480, 640) int) images of the camera."""
    diagram, camera = sim["diagram"], sim["camera"]
    context = context if context is not None else diagram.CreateDefaultContext()
    cam_context = camera.GetMyContextFromRoot(context)
    rgb = camera.color_image_output_port().Eval(cam_context).data[:, :, :3].copy()
    label = camera.label_image_output_port().Eval(cam_context).data[:, :, 0].astype(int)
    return rgb, label


def _body_label(sim: dict, name: str) -> int:
    return int(sim["plant"].GetBodyByName(name, sim["model"]).index())


def _swing_leaves_aside(sim: dict, scene, context) -> None:
    """Puts every leaf at its joint limit on the side away from the view centre."""
    plant = sim["plant"]
    plant_context = plant.GetMyMutableContextFromRoot(context)
    for leaf in scene.leaves:
        sign = 1.0 if leaf.hinge_W[1] <= scene.target.top_W[1] else -1.0
        # A rotation q about +x moves a hanging blade towards +y for q > 0, -y for q < 0.
        plant.GetJointByName(leaf.joint_name, sim["model"]).set_angle(plant_context, -1.35 * sign)


# --------------------------------------------------------------------------- vine


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5, 6, 7])
def test_vine_parses_with_springs_and_own_bodies(seed):
    scene = make_vine_scene(seed, VineSceneConfig(background="busy" if seed % 2 else "white"))
    sim = _build(scene.sdf)
    plant, model = sim["plant"], sim["model"]
    assert plant.GetModelInstanceName(model) == scene.model_name
    assert 1 <= len(scene.stems) <= 3 and 0 <= scene.target_index < len(scene.stems)
    assert np.allclose(scene.task_plane_normal_W, [-1, 0, 0])
    springs = {}
    for i in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(i))
        if isinstance(element, RevoluteSpring):
            springs[element.joint().name()] = element
    assert len(springs) == len(scene.leaves) >= 2
    names = set()
    for leaf in scene.leaves:
        joint = plant.GetJointByName(leaf.joint_name, model)
        assert joint.child_body().name() == leaf.body_name
        assert joint.default_damping() == pytest.approx(leaf.damping, rel=1e-6)
        assert springs[leaf.joint_name].default_stiffness() == pytest.approx(
            leaf.stiffness, rel=1e-6
        )
        spring = springs[leaf.joint_name]
        assert spring.default_nominal_angle() == pytest.approx(leaf.spring_reference, abs=1e-9)
        assert 0.0005 < leaf.mass < 0.02 and 0.08 <= leaf.length <= 0.15
        names.add(leaf.body_name)
    for stem in scene.stems:
        names |= {stem.body_name, stem.bunch_body_name}
        length = stem.top_W[2] - stem.bottom_W[2]
        assert 0.03 < length < 0.10 and 0.15 <= stem.bunch_length <= 0.20
        assert -0.03 <= stem.top_W[0] <= 0.03
    # Every stem, bunch and leaf is its own body.
    assert len(names) == len(scene.leaves) + 2 * len(scene.stems)
    for name in names:
        assert plant.HasBodyNamed(name, model)
    if scene.background == "busy":
        assert scene.texture_path is not None and scene.texture_path.endswith(".png")


def test_vine_same_seed_same_sdf_different_seed_different():
    assert make_vine_scene(11).sdf == make_vine_scene(11).sdf != make_vine_scene(12).sdf


@pytest.mark.slow
def test_vine_same_seed_same_image_different_seed_different():
    a, b, c = make_vine_scene(11), make_vine_scene(11), make_vine_scene(12)
    rgb_a, _ = _render(_build(a.sdf, camera=True))
    rgb_b, _ = _render(_build(b.sdf, camera=True))
    rgb_c, _ = _render(_build(c.sdf, camera=True))
    assert np.array_equal(rgb_a, rgb_b)
    assert np.abs(rgb_a.astype(int) - rgb_c.astype(int)).sum() > 1000


# SHA-256 of the SDF of three scenes every measured success rate was taken on (the table's first
# random-view scene, the example's default, a busy-background evaluation scene's geometry):
# a change to the generator that moves them invalidates the figures in the READMEs.
MEASURED_SCENE_SDF_SHA256 = {
    5000: "e3ec4f176357373182c6710f91e0a5ee11a2816c87d961589368c0de510ba136",
    7000: "240b3c617d23be6cf60ebc691081c0343de958c37e410ce3a3a0f1b7a234ce4c",
    9100: "184baafe4472d114a78bd636f78d8a2a067d9f6c74e573f1fed69c4c296da84a",
}


@pytest.mark.parametrize("seed", sorted(MEASURED_SCENE_SDF_SHA256))
def test_vine_scenes_of_the_measured_figures_are_unchanged(seed):
    digest = hashlib.sha256(make_vine_scene(seed).sdf.encode()).hexdigest()
    assert digest == MEASURED_SCENE_SDF_SHA256[seed]


def test_vine_berries_keep_their_spacing():
    rng = np.random.default_rng(4)
    centres, radii = vine_parts.berries(rng, 0.16, 0.11, 0.009, 0.002)
    assert 10 <= len(centres) <= 90 and centres.shape == (len(radii), 3)
    gaps = np.linalg.norm(centres[:, None] - centres[None], axis=2)
    limits = 0.85 * (radii[:, None] + radii[None])
    off_diagonal = ~np.eye(len(radii), dtype=bool)
    assert np.all(gaps[off_diagonal] >= limits[off_diagonal])


@pytest.mark.slow
def test_vine_labels_mark_leaves_stems_and_target_is_hidden_at_rest():
    for seed in (0, 3):
        scene = make_vine_scene(seed)
        sim = _build(scene.sdf, camera=True)
        rgb, label = _render(sim)
        assert rgb.std() > 5.0
        target = scene.target
        stem_label = _body_label(sim, target.body_name)
        occluders = [leaf for leaf in scene.leaves if leaf.occludes == scene.target_index]
        assert occluders
        for leaf in occluders:
            assert (label == _body_label(sim, leaf.body_name)).sum() > 500
        assert (label == _body_label(sim, target.bunch_body_name)).sum() > 1000
        visible_at_rest = int((label == stem_label).sum())

        context = sim["diagram"].CreateDefaultContext()
        _swing_leaves_aside(sim, scene, context)
        _, label_open = _render(sim, context)
        revealed = int((label_open == stem_label).sum())
        # The stem (3.5 mm radius, 4-7 cm long) is ~ 6 px wide and 35-60 px tall at 0.68 m.
        assert revealed > 100
        assert visible_at_rest < 0.3 * revealed, (seed, visible_at_rest, revealed)
        # Revealed stem pixels lie where the stem projects.
        rows, cols = np.nonzero(label_open == stem_label)
        depth = target.top_W[0] + 0.68
        u_top = 319.5 - 615.0 * target.top_W[1] / depth
        assert abs(np.median(cols) - u_top) < 25


def test_vine_leaves_rest_at_their_sdf_pose():
    scene = make_vine_scene(2)
    sim = _build(scene.sdf)
    simulator = Simulator(sim["diagram"])
    simulator.AdvanceTo(1.0)
    plant_context = sim["plant"].GetMyContextFromRoot(simulator.get_context())
    for leaf in scene.leaves:
        q = sim["plant"].GetJointByName(leaf.joint_name, sim["model"]).get_angle(plant_context)
        assert abs(q) < 1e-3, (leaf.joint_name, q)


def test_pushed_leaf_moves_and_springs_back():
    scene = make_vine_scene(4)
    leaf = next(lf for lf in scene.leaves if lf.occludes == scene.target_index)
    # The pusher slides along +y through the blade's middle, in the leaf's own plane: from
    # 12 cm on one side to 5 cm past the blade centre, then back out of the way.
    pusher = {
        "p_WO": leaf.blade_centre_W,
        "axis": (0, 1, 0),
        "times": [0.0, 0.2, 1.0, 1.4, 2.2, 4.0],
        "q": [-0.12, -0.12, 0.05, 0.05, -0.14, -0.14],
    }
    sim = _build(scene.sdf, pusher=pusher)
    plant, model = sim["plant"], sim["model"]
    simulator = Simulator(sim["diagram"])
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    body = plant.GetBodyByName(leaf.body_name, model)
    joint = plant.GetJointByName(leaf.joint_name, model)

    def blade_y():
        X_WB = plant.EvalBodyPoseInWorld(plant_context, body)
        return X_WB.multiply(np.array([0.0, 0.0, -(0.15 * leaf.length + leaf.length / 2)]))[1]

    y_rest = blade_y()
    largest = 0.0
    for t in np.arange(0.05, 1.41, 0.05):
        simulator.AdvanceTo(t)
        largest = max(largest, abs(blade_y() - y_rest))
    assert largest > 0.04, largest
    simulator.AdvanceTo(4.0)
    assert abs(blade_y() - y_rest) < 0.005
    assert abs(joint.get_angle(plant_context)) < 0.05
    # Nothing blew up: every leaf is within its limits and nearly still.
    v = plant.GetVelocities(plant_context, model)
    assert np.all(np.isfinite(v)) and np.abs(v).max() < 0.2


def test_busy_textures_are_generated_from_their_seed():
    for seed in COMMITTED_TEXTURE_SEEDS[:2]:
        committed = cv2.cvtColor(cv2.imread(str(committed_texture_path(seed))), cv2.COLOR_BGR2RGB)
        assert np.array_equal(committed, make_busy_texture(seed))
    assert not np.array_equal(make_busy_texture(5, (64, 80)), make_busy_texture(6, (64, 80)))


def test_shapes_textures_are_seeded_and_unlike_the_busy_ones(tmp_path):
    a = make_shapes_texture(5, (64, 80))
    assert a.shape == (64, 80, 3) and a.dtype == np.uint8
    assert np.array_equal(a, make_texture("shapes", 5, (64, 80)))
    assert not np.array_equal(a, make_shapes_texture(6, (64, 80)))
    assert not np.array_equal(a, make_busy_texture(5, (64, 80)))
    path = texture_path(5, tmp_path, kind="shapes")
    assert path == (tmp_path / "shapes_5.png").resolve() and path.is_file()
    assert texture_path(1) == committed_texture_path(1)
    assert texture_path(1, tmp_path) == (tmp_path / "busy_1.png").resolve()
    with pytest.raises(ValueError, match="kind: expected one of"):
        make_texture("stripes", 5)
    with pytest.raises(ValueError, match="kind: expected one of"):
        texture_path(5, tmp_path, kind="stripes")
    with pytest.raises(ValueError, match="seed: expected a non-negative integer"):
        make_shapes_texture(-1)


@pytest.mark.parametrize("kind", ["busy", pytest.param("shapes", marks=pytest.mark.slow)])
def test_textured_backgrounds_render_textured(kind, tmp_path):
    white = make_vine_scene(8, VineSceneConfig(background="white"))
    busy = make_vine_scene(8, VineSceneConfig(background=kind, texture_cache_dir=str(tmp_path)))
    assert busy.texture_path == str((tmp_path / f"{kind}_8.png").resolve())
    rgb_w, label_w = _render(_build(white.sdf, camera=True))
    rgb_b, _ = _render(_build(busy.sdf, camera=True))
    # The base body (board, branch, stalks) has body index 1; the bottom rows show only board.
    board = label_w == 1
    board[:430] = False
    assert board.sum() > 20_000
    assert rgb_w[board].std() < 25.0 and rgb_b[board].std() > 25.0
    if kind == "busy":
        assert rgb_b[board].mean(axis=0)[1] > rgb_b[board].mean(axis=0)[2]  # greenish


@pytest.mark.parametrize(
    "field, value",
    [
        ("background", "grey"),
        ("num_bunches", (0, 2)),
        ("num_bunches", (2, 1)),
        ("bunch_length", (0.15, 0.3)),
        ("leaf_length", (0.05, 0.1)),
        ("leaf_stiffness", (-1.0, 0.1)),
        ("leaf_damping_ratio", 0.0),
        ("task_plane_x", 0.0),
        ("occluding_leaves", (1.5, 2)),
    ],
)
def test_vine_bad_config_names_the_field(field, value):
    config = dataclasses.replace(VineSceneConfig(), **{field: value})
    with pytest.raises(ValueError, match=field):
        make_vine_scene(0, config)


def test_vine_bad_seed():
    with pytest.raises(ValueError, match="seed"):
        make_vine_scene(-1)
    with pytest.raises(ValueError, match="seed"):
        make_vine_scene(1.5)


# --------------------------------------------------------------------------- clutter


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_clutter_parses_without_overlap_and_target_is_surrounded(seed):
    scene = make_clutter_scene(seed)
    assert 6 <= len(scene.objects) <= 15
    assert scene.target_kind in TARGET_KINDS and scene.target.kind == scene.target_kind
    assert np.allclose(scene.task_plane_normal_W, [0, 0, 1])
    assert scene.task_plane_point_W[2] == scene.table_top_z
    # Footprints are disjoint and on the table.
    objects = scene.objects
    for i, a in enumerate(objects):
        p = a.pose.translation()
        assert p[2] == pytest.approx(scene.table_top_z, abs=0.002)
        half = np.array(scene.table_size_xy) / 2
        assert np.all(np.abs(p[:2] - scene.table_centre_W[:2]) + a.footprint_radius <= half)
        for b in objects[i + 1 :]:
            gap = np.linalg.norm(p[:2] - b.pose.translation()[:2])
            assert gap >= a.footprint_radius + b.footprint_radius + 0.005
    target = scene.target
    neighbours = [
        o
        for o in objects
        if o is not target
        and np.linalg.norm(o.pose.translation()[:2] - target.pose.translation()[:2])
        <= target.footprint_radius + o.footprint_radius + 0.05
    ]
    assert len(neighbours) >= 3
    # Drake agrees: no geometry touches any other one at the initial pose.
    sim = _build(scene.sdf)
    context = sim["diagram"].CreateDefaultContext()
    query = (
        sim["plant"]
        .get_geometry_query_input_port()
        .Eval(sim["plant"].GetMyContextFromRoot(context))
    )
    assert query.ComputePointPairPenetration() == []
    plant, model = sim["plant"], sim["model"]
    masses = [plant.GetBodyByName(o.name, model).default_mass() for o in objects]
    assert np.allclose(masses, [o.mass for o in objects])
    assert all(0.04 <= m <= 0.6 for m in masses)
    assert all(plant.GetBodyByName(o.name, model).is_floating_base_body() for o in objects)


def test_clutter_same_seed_same_sdf_different_seed_different():
    assert make_clutter_scene(21).sdf == make_clutter_scene(21).sdf
    assert make_clutter_scene(21).sdf != make_clutter_scene(22).sdf


@pytest.mark.parametrize("kind", TARGET_KINDS)
def test_clutter_target_kind_can_be_chosen(kind):
    scene = make_clutter_scene(7, ClutterSceneConfig(target_kind=kind, num_objects=(6, 6)))
    assert scene.target_kind == kind and len(scene.objects) == 6


def test_clutter_target_is_the_only_object_of_its_kind():
    for seed in range(12):
        scene = make_clutter_scene(seed, ClutterSceneConfig(num_objects=(15, 15)))
        kinds = [o.kind for o in scene.objects]
        assert kinds.count(scene.target_kind) == 1


@pytest.mark.parametrize("seed", [0, 3])
def test_clutter_settles_without_explosion(seed):
    scene = make_clutter_scene(seed, ClutterSceneConfig(num_objects=(12, 15)))
    sim = _build(scene.sdf)
    plant, model = sim["plant"], sim["model"]
    simulator = Simulator(sim["diagram"])
    simulator.AdvanceTo(1.0)
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    for o in scene.objects:
        body = plant.GetBodyByName(o.name, model)
        X_WO = plant.EvalBodyPoseInWorld(plant_context, body)
        moved = np.linalg.norm(X_WO.translation() - o.pose.translation())
        assert moved < 0.01, (o.name, o.kind, moved)
        # Still upright.
        assert X_WO.rotation().matrix()[2, 2] > 0.99, (o.name, o.kind)
        V = plant.EvalBodySpatialVelocityInWorld(plant_context, body)
        assert np.linalg.norm(V.translational()) < 0.01 and np.linalg.norm(V.rotational()) < 0.1


def test_an_object_knocked_off_the_table_rests_on_the_floor_nobody_sees():
    scene = make_clutter_scene(4)
    sim = _build(scene.sdf)
    plant, model = sim["plant"], sim["model"]
    inspector = sim["scene_graph"].model_inspector()
    floors = [g for g in inspector.GetAllGeometryIds() if inspector.GetName(g).endswith("floor")]
    assert len(floors) == 1
    assert inspector.GetProximityProperties(floors[0]) is not None
    assert inspector.GetIllustrationProperties(floors[0]) is None
    assert inspector.GetPerceptionProperties(floors[0]) is None
    simulator = Simulator(sim["diagram"])
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    body = plant.GetBodyByName(scene.objects[1].name, model)
    beside = scene.table_centre_W + [0.0, scene.table_size_xy[1] / 2 + 0.3, 0.0]
    plant.SetFreeBodyPose(context, body, RigidTransform(beside))
    simulator.AdvanceTo(1.5)
    X_WO = plant.EvalBodyPoseInWorld(context, body)
    assert -0.01 < X_WO.translation()[2] < 0.2, X_WO.translation()
    V = plant.EvalBodySpatialVelocityInWorld(context, body)
    assert np.linalg.norm(V.translational()) < 0.05


@pytest.mark.parametrize(
    "field, value",
    [
        ("num_objects", (5, 10)),
        ("num_objects", (6, 16)),
        ("target_kinds", ("mug", "plate")),
        ("target_kinds", ()),
        ("target_kind", "bottle"),
        ("num_neighbours", (1, 3)),
        ("neighbour_gap", (0.0, 0.04)),
        ("table_top_z", 0.2),
        ("table_centre_x", 1.0),
    ],
)
def test_clutter_bad_config_names_the_field(field, value):
    config = dataclasses.replace(ClutterSceneConfig(), **{field: value})
    with pytest.raises(ValueError, match=field):
        make_clutter_scene(0, config)
    with pytest.raises(ValueError, match="seed"):
        make_clutter_scene(-3)


def test_add_scene_helpers_weld_base_and_report_labels():
    vine, clutter = make_vine_scene(1), make_clutter_scene(1)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=TIME_STEP), builder)
    # Another model first, so that body indices are not the ones of a lone vine.
    clutter_instance = AddClutterScene(plant, clutter)
    vine_instance = AddVineScene(plant, vine)
    plant.Finalize()
    labels = vine.BodyLabels(plant, vine_instance)
    assert len(set(labels.values())) == len(labels) == 1 + 2 * len(vine.stems) + len(vine.leaves)
    assert min(labels.values()) > len(clutter.objects)
    context = plant.CreateDefaultContext()
    for instance in (vine_instance, clutter_instance):
        X_WB = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName("base", instance))
        assert X_WB.IsExactlyIdentity()
    target = plant.GetBodyByName(clutter.target_name, clutter_instance)
    X_WT = plant.EvalBodyPoseInWorld(context, target)
    assert X_WT.IsNearlyEqualTo(clutter.target.pose, 1e-9)
