"""The mock-up vine (`diagrams/unveil/ivy_scene.py`): determinism, the plant it parses into, its
leaves at rest, what hides the target stem, its lights, and what it refuses.

Small plants and renders are built here with the unveil station's plant config and camera (the
camera fixed at the default viewpoint); the station itself once per seed of STATION_SEEDS.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams, Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import ForceElementIndex, RevoluteJoint, RevoluteSpring
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import RgbdSensor

from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.diagrams.unveil.ivy_scene import (
    CHAIN_SPACING,
    MAX_CHAIN_LEAVES,
    REACH_RADIUS,
    blade_centre_W,
    draw_mockup_layout,
    make_mockup_scene,
    write_mockup_sdf,
)
from rgb2dmp.diagrams.unveil.scene import (
    AddVineScene,
    VineSceneConfig,
    make_vine_scene,
)
from rgb2dmp.diagrams.unveil.success import (
    SUCCESS_VISIBLE_FRACTION,
    HiddenBodies,
    MeasureStemVisibility,
)
from rgb2dmp.diagrams.unveil.task import UnveilSpec, unveil_scenario
from rgb2dmp.diagrams.unveil.vine_parts import DEFAULT_CAMERA_POSITION_W
from rgb2dmp.diagrams.unveil.vines import make_unveil_scene

MOCKUP = VineSceneConfig(vine="mockup")
UNVEIL = load_scenario("unveil")
"""The station's plant config (SAP, 2 ms) and camera (640 x 480, fx = fy = 615 px)."""
REACH_LIFT = 0.06
"""The reach disc's centre lies this far (m) above the target stem's bottom (REACH_RADIUS)."""
STATION_SEEDS = (0, 7, 18)


def _chains(layout):
    return [leaf for leaf in layout.leaves if leaf.chain]


def _statics(layout):
    return [leaf for leaf in layout.leaves if not leaf.chain]


def _Plant(sdf: str, builder: DiagramBuilder | None = None):
    """(plant, scene graph, model instance): ``sdf`` parsed by AddVineScene."""
    builder = builder or DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(UNVEIL.plant_config, builder)
    instance = AddVineScene(plant, SimpleNamespace(sdf=sdf))
    plant.Finalize()
    return plant, scene_graph, instance


def _Render(sdf: str, lights=(), hidden_bodies=()):
    """(rgb (480, 640, 3) uint8, label (480, 640) int, plant, instance) from the default camera
    with the renderer's ``lights`` (none: its headlight), the bodies named ``hidden_bodies``
    without their perception role."""
    builder = DiagramBuilder()
    plant, scene_graph, instance = _Plant(sdf, builder)
    for name in hidden_bodies:
        body = plant.GetBodyByName(name, instance)
        frame_id = plant.GetBodyFrameIdOrThrow(body.index())
        scene_graph.RemoveRole(plant.get_source_id(), frame_id, Role.kPerception)
    params = RenderEngineVtkParams(lights=list(lights))
    scene_graph.AddRenderer(UNVEIL.camera.renderer_name, MakeRenderEngineVtk(params))
    # Optical axis +x, image x along world -y, image y along world -z.
    R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    X_WC = RigidTransform(R_WC, DEFAULT_CAMERA_POSITION_W)
    world_frame_id = plant.GetBodyFrameIdOrThrow(plant.world_body().index())
    camera = builder.AddSystem(RgbdSensor(world_frame_id, X_WC, *UNVEIL.camera.MakeCameras()))
    builder.Connect(scene_graph.get_query_output_port(), camera.query_object_input_port())
    diagram = builder.Build()
    camera_context = camera.GetMyContextFromRoot(diagram.CreateDefaultContext())
    rgb = camera.color_image_output_port().Eval(camera_context).data[:, :, :3].copy()
    label = camera.label_image_output_port().Eval(camera_context).data[:, :, 0].astype(int)
    return rgb, label, plant, instance


def _pixels_of(label, plant, instance, body_name: str) -> int:
    return int(np.count_nonzero(label == int(plant.GetBodyByName(body_name, instance).index())))


# --------------------------------------------------------------------------- determinism


def test_same_seed_and_config_give_identical_sdf_and_layout_other_seeds_differ():
    config = VineSceneConfig(vine="mockup")
    layout = draw_mockup_layout(3, config)
    assert draw_mockup_layout(3, config) == layout
    sdf = make_mockup_scene(3, config).sdf
    assert sdf.encode() == make_mockup_scene(3, config).sdf.encode()
    assert sdf == write_mockup_sdf(layout)
    assert config == VineSceneConfig(vine="mockup")  # the caller's config is not modified
    other = draw_mockup_layout(4, config)
    assert other != layout
    assert write_mockup_sdf(other) != sdf


# --------------------------------------------------------------------------- the plant


@pytest.mark.parametrize("seed", [0, 5])
def test_sdf_parses_with_each_leafs_petiole_blade_bend_twist_and_springs(seed):
    scene = make_mockup_scene(seed, MOCKUP)
    plant, _, instance = _Plant(scene.sdf)
    assert scene.leaves
    # base is welded: every position of the plant is a leaf joint's.
    assert plant.num_positions() == 2 * len(scene.leaves)
    leaf_joints = set()
    for leaf in scene.leaves:
        petiole, blade = leaf.all_body_names()
        assert (petiole, blade) == (f"{leaf.body_name}_petiole", leaf.body_name)
        for name in (petiole, blade):
            plant.GetBodyByName(name, instance)
        bend, twist = leaf.joint_names
        assert bend == leaf.joint_name
        assert plant.GetJointByName(bend, instance).child_body().name() == petiole
        assert plant.GetJointByName(twist, instance).parent_body().name() == petiole
        assert plant.GetJointByName(twist, instance).child_body().name() == blade
        for name in (bend, twist):
            joint = plant.GetJointByName(name, instance)
            assert isinstance(joint, RevoluteJoint)
            assert joint.default_damping() > 0.0
        leaf_joints |= {bend, twist}
    springs = {}
    for i in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(i))
        if isinstance(element, RevoluteSpring):
            springs[element.joint().name()] = element
    assert set(springs) == leaf_joints
    for leaf in scene.leaves:
        spring = springs[leaf.joint_name]
        assert spring.default_stiffness() == pytest.approx(leaf.stiffness, rel=1e-6)
        assert spring.default_nominal_angle() == pytest.approx(leaf.spring_reference, rel=1e-6)
    labels = scene.BodyLabels(plant, instance)
    assert all(name in labels for leaf in scene.leaves for name in leaf.all_body_names())


def test_leaves_rest_at_their_sdf_pose_with_nothing_touching():
    scene = make_mockup_scene(0, MOCKUP)
    assert scene.leaves
    builder = DiagramBuilder()
    plant, _, instance = _Plant(scene.sdf, builder)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(1.0)
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    for leaf in scene.leaves:
        for name in leaf.joint_names:
            q = plant.GetJointByName(name, instance).get_angle(plant_context)
            assert abs(q) < 1e-3, (name, q)


# --------------------------------------------------------------------------- the leaves


@pytest.mark.parametrize("seed", range(8))
def test_base_leaves_stay_behind_the_stems_in_reach_and_chains_hang_at_the_task_plane(seed):
    layout = draw_mockup_layout(seed, MOCKUP)
    target = layout.bunches[layout.target_index]
    reach_W = np.asarray(target.stem_bottom_W) + np.array([0.0, 0.0, REACH_LIFT])
    stems_x = max(bunch.stem_top_W[0] for bunch in layout.bunches)
    for k, leaf in enumerate(_statics(layout)):
        assert leaf.occludes != layout.target_index, k
        if np.linalg.norm((blade_centre_W(leaf) - reach_W)[1:]) < REACH_RADIUS:
            assert leaf.attach_W[0] > stems_x, (k, leaf.attach_W)
    chains = _chains(layout)
    assert 0 < len(chains) <= MAX_CHAIN_LEAVES
    assert any(leaf.occludes == layout.target_index for leaf in chains)
    depths = np.array([leaf.attach_W[0] for leaf in chains])
    assert np.allclose(np.diff(np.sort(depths)), CHAIN_SPACING, atol=1e-9)
    assert depths.mean() == pytest.approx(MOCKUP.task_plane_x, abs=1e-9)
    off_plane = np.abs(depths - MOCKUP.task_plane_x)
    assert np.all(off_plane <= (MAX_CHAIN_LEAVES - 1) / 2 * CHAIN_SPACING + 1e-9)
    assert np.all(depths < stems_x)
    # The target's occluders hang nearest the task plane.
    occluder = np.array([leaf.occludes == layout.target_index for leaf in chains])
    if not occluder.all():
        assert off_plane[occluder].max() <= off_plane[~occluder].min() + 1e-9


@pytest.mark.parametrize("seed", [0, 3, 12, 17, 20])
def test_nothing_the_tool_cannot_move_hides_the_target_stem(seed):
    layout = draw_mockup_layout(seed, MOCKUP)
    stem_name = f"stem_{layout.target_index}"
    bare = _Render(write_mockup_sdf(dataclasses.replace(layout, leaves=())))
    chain_bodies = [
        name for leaf in make_mockup_scene(seed, MOCKUP).leaves for name in leaf.all_body_names()
    ]
    dressed = _Render(write_mockup_sdf(layout), hidden_bodies=chain_bodies)
    bare_pixels = _pixels_of(bare[1], *bare[2:], stem_name)
    assert bare_pixels > 100
    # The base's leaves and stalks cover none of it (2 % spared for a rim pixel or two).
    assert _pixels_of(dressed[1], *dressed[2:], stem_name) >= 0.98 * bare_pixels


# --------------------------------------------------------------------------- the station


@pytest.fixture(scope="module", params=STATION_SEEDS)
def station(request):
    return MakeStation(unveil_scenario(UnveilSpec(request.param, vine="mockup")))


def test_target_stem_is_hidden_at_the_start_from_the_default_camera(station):
    visibility = MeasureStemVisibility(station.diagram, station.info, station.CreateContext())
    assert visibility.unoccluded_pixels > 100  # the stem is in view
    assert visibility.stem_index == visibility.scene_target_index
    assert visibility.visible_stem_fraction < 0.5 * SUCCESS_VISIBLE_FRACTION, visibility
    assert not visibility.success


def test_the_reference_render_hides_every_leaf_body_petioles_included(station):
    info = station.info
    hidden = {body.name() for body in HiddenBodies(info)}
    leaf_bodies = {name for leaf in info.scene.leaves for name in leaf.all_body_names()}
    assert leaf_bodies <= hidden
    assert sum(name.endswith("_petiole") for name in leaf_bodies) == len(info.scene.leaves)


def test_the_station_renderer_carries_the_scenes_lights(station):
    info = station.info
    lights = info.scene.lights
    assert {light.frame for light in lights} == {"camera", "world"}
    key = next(light for light in lights if light.frame == "world")
    # A key light on the sheet's front (facing -x) from above.
    assert key.direction[0] > 0.0 and key.direction[2] < 0.0
    text = info.render_scene_graph.GetRendererParameterYaml(info.scenario.camera.renderer_name)
    params = yaml_load_typed(
        schema=RenderEngineVtkParams, data=text, child_name="RenderEngineVtkParams"
    )
    assert len(params.lights) == len(lights)
    for used, light in zip(params.lights, lights, strict=True):
        assert (used.type, used.frame) == (light.type, light.frame)
        assert used.intensity == pytest.approx(light.intensity)
        assert np.allclose(used.direction, light.direction)
        assert np.allclose(used.color.rgba, light.color.rgba)


def test_the_scenes_lights_change_the_image():
    scene = make_mockup_scene(1, MOCKUP)
    lit = _Render(scene.sdf, lights=scene.lights)[0].astype(int)
    headlight = _Render(scene.sdf)[0].astype(int)
    assert np.abs(lit - headlight).mean() > 5.0


# --------------------------------------------------------------------------- dispatch and refusals


def test_make_vine_scene_refuses_the_mockup_in_one_line_and_make_unveil_scene_dispatches():
    with pytest.raises(ValueError, match="vine") as refused:
        make_vine_scene(2, MOCKUP)
    assert "\n" not in str(refused.value)
    assert make_unveil_scene(2, MOCKUP).sdf == make_mockup_scene(2, MOCKUP).sdf
    assert make_unveil_scene(2, MOCKUP).lights
    sparse = make_unveil_scene(2, VineSceneConfig(vine="sparse"))
    assert sparse.sdf == make_vine_scene(2).sdf == make_unveil_scene(2).sdf
    assert sparse.lights == ()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("num_bunches", (0, 2)),
        ("bunch_length", (0.05, 0.2)),
        ("stem_length", (0.04, 0.2)),
        ("stem_radius", 0.02),
        ("leaf_length", (0.02, 0.1)),
        ("leaf_areal_density", 5.0),
        ("leaf_stiffness", (0.0, 0.02)),
        ("leaf_damping_ratio", 3.0),
        ("leaf_friction", 0.0),
        ("task_plane_x", 0.0),
    ],
)
def test_a_config_field_out_of_range_is_refused_naming_it(field, value):
    config = dataclasses.replace(MOCKUP, **{field: value})
    for make in (draw_mockup_layout, make_mockup_scene, make_unveil_scene):
        with pytest.raises(ValueError, match=field):
            make(0, config)


@pytest.mark.parametrize("seed", [-1, 1.5, "3"])
def test_a_bad_seed_is_refused(seed):
    with pytest.raises(ValueError, match="seed"):
        make_mockup_scene(seed, MOCKUP)
