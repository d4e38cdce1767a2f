"""The seeded layouts of the vine and clutter scenes and the SDF written from them.

A layout is drawn from (seed, config) alone; the writer draws nothing, and what it writes is
what Drake's parser builds: hand-made layouts parse into the bodies, masses, poses and springs
they describe.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ForceElementIndex, RevoluteSpring
from pydrake.systems.framework import DiagramBuilder

from rgb2dmp.diagrams.grasp.scene import (
    ClutterLayout,
    ClutterSceneConfig,
    ObjectLayout,
    ObjectShape,
    TableLayout,
    draw_clutter_layout,
    make_clutter_scene,
    write_clutter_sdf,
)
from rgb2dmp.diagrams.unveil.scene import (
    BranchLayout,
    BunchLayout,
    LeafLayout,
    VineLayout,
    VineSceneConfig,
    draw_vine_layout,
    make_vine_scene,
    write_vine_sdf,
)


def _parse(sdf: str):
    """A fresh plant + SceneGraph with the model's ``base`` welded to the world, finalized."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    (model,) = Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", model))
    plant.Finalize()
    return plant, scene_graph, model


def _num_collisions(plant, scene_graph, body) -> int:
    frame_id = plant.GetBodyFrameIdOrThrow(body.index())
    return len(scene_graph.model_inspector().GetGeometries(frame_id, Role.kProximity))


# --------------------------------------------------------------------------- vine


@pytest.mark.parametrize("config", [None, VineSceneConfig(num_bunches=(3, 3))])
def test_vine_layout_is_a_function_of_the_seed(config):
    assert draw_vine_layout(11, config) == draw_vine_layout(11, config)
    assert draw_vine_layout(11, config) != draw_vine_layout(12, config)


def test_vine_sdf_is_written_from_the_layout_alone():
    layout = draw_vine_layout(7000)
    assert write_vine_sdf(layout) == write_vine_sdf(layout) == make_vine_scene(7000).sdf
    stiffer = dataclasses.replace(layout.leaves[0], stiffness=0.5)
    changed = dataclasses.replace(layout, leaves=(stiffer, *layout.leaves[1:]))
    assert "<spring_stiffness>5.000000000e-01</spring_stiffness>" in write_vine_sdf(changed)
    assert write_vine_sdf(changed) != write_vine_sdf(layout)


def test_vine_scene_reports_its_layout():
    layout = draw_vine_layout(8003)
    scene = make_vine_scene(8003)
    assert scene.target_index == layout.target_index
    assert [s.num_berries for s in scene.stems] == [len(b.berry_radii) for b in layout.bunches]
    assert [lf.stiffness for lf in scene.leaves] == [lf.stiffness for lf in layout.leaves]
    assert np.array_equal(scene.branch_points_W, layout.branch.points_W)


def test_vine_layout_refuses_a_bad_config_by_name():
    with pytest.raises(ValueError, match="num_bunches"):
        draw_vine_layout(0, VineSceneConfig(num_bunches=(0, 2)))


def test_hand_made_vine_layout_parses_into_its_bodies_and_spring():
    ys = np.linspace(-0.6, 0.6, 7)
    branch = BranchLayout(0.01, tuple((-0.005, float(y), 1.1) for y in ys))
    bunch = BunchLayout(
        stem_top_W=(0.0, 0.0, 1.095),
        stem_bottom_W=(0.0, 0.0, 1.045),
        stem_length=0.05,
        stem_radius=0.0035,
        length=0.15,
        berry_centres_B=((0.0, 0.0, -0.01), (0.0, 0.02, -0.04), (0.0, -0.02, -0.04)),
        berry_radii=(0.009, 0.009, 0.008),
        berry_rgba=((0.3, 0.08, 0.3, 1.0),) * 3,
    )
    leaf = LeafLayout(
        hinge_W=(-0.05, 0.01, 1.11),
        length=0.12,
        width=0.11,
        rest_tilt=0.1,
        mass=0.004,
        stiffness=0.03,
        damping=0.002,
        spring_reference=0.02,
        rgba=(0.2, 0.5, 0.16, 1.0),
        friction=0.6,
        occludes=0,
    )
    plant, _, model = _parse(write_vine_sdf(VineLayout(None, branch, (bunch,), (leaf,), 0)))
    assert all(plant.HasBodyNamed(n, model) for n in ("base", "stem_0", "bunch_0", "leaf_0"))
    assert plant.GetBodyByName("leaf_0", model).default_mass() == pytest.approx(0.004)
    hinge = plant.GetJointByName("leaf_0_hinge", model)
    assert hinge.default_damping() == pytest.approx(0.002)
    springs = [
        plant.get_force_element(ForceElementIndex(i)) for i in range(plant.num_force_elements())
    ]
    (spring,) = [s for s in springs if isinstance(s, RevoluteSpring)]
    assert spring.default_stiffness() == pytest.approx(0.03)
    assert spring.default_nominal_angle() == pytest.approx(0.02)


# --------------------------------------------------------------------------- clutter


@pytest.mark.parametrize("config", [None, ClutterSceneConfig(target_kind="ball")])
def test_clutter_layout_is_a_function_of_the_seed(config):
    assert draw_clutter_layout(120000, config) == draw_clutter_layout(120000, config)
    assert draw_clutter_layout(120000, config) != draw_clutter_layout(120001, config)


def test_clutter_sdf_is_written_from_the_layout_alone():
    layout = draw_clutter_layout(130000)
    assert write_clutter_sdf(layout) == write_clutter_sdf(layout)
    assert write_clutter_sdf(layout) == make_clutter_scene(130000).sdf
    moved = dataclasses.replace(layout.objects[0], pose=(0.1, 0.2, 0.721, 0.0))
    changed = dataclasses.replace(layout, objects=(moved, *layout.objects[1:]))
    link = '<link name="object_0"><pose>0.100000 0.200000 0.721000 0.000000 0.000000 0.000000'
    assert link in write_clutter_sdf(changed) and link not in write_clutter_sdf(layout)


def test_clutter_scene_reports_its_layout():
    layout = draw_clutter_layout(120005)
    scene = make_clutter_scene(120005)
    assert scene.target_kind == layout.target_kind == scene.target.kind
    assert [o.name for o in scene.objects] == [o.name for o in layout.objects]
    assert [o.mass for o in scene.objects] == [o.shape.mass for o in layout.objects]


def test_hand_made_clutter_layout_with_two_objects_parses_at_its_poses():
    mug = ObjectShape("mug", (0.042, 0.095), 0.33, (0.8, 0.15, 0.12, 1.0), 0.6, 1e6)
    book = ObjectShape("book", (0.13, 0.18, 0.03), 0.3, (0.1, 0.3, 0.7, 1.0), 0.5, 8e5)
    layout = ClutterLayout(
        TableLayout(centre_x=0.05, top_z=0.72),
        (
            ObjectLayout("object_0", mug, (0.05, 0.0, 0.721, 0.5)),
            ObjectLayout("object_1", book, (0.05, 0.2, 0.721, -1.0)),
        ),
    )
    assert layout.target_kind == "mug"
    plant, scene_graph, model = _parse(write_clutter_sdf(layout))
    assert plant.num_bodies() == 4  # world, the table, two objects
    for item in layout.objects:
        body = plant.GetBodyByName(item.name, model)
        assert body.is_floating_base_body()
        assert body.default_mass() == pytest.approx(item.shape.mass)
        X_WO = plant.GetDefaultFloatingBaseBodyPose(body)
        assert np.allclose(X_WO.translation(), item.pose[:3], atol=1e-9)
        assert X_WO.rotation().ToRollPitchYaw().yaw_angle() == pytest.approx(item.pose[3])
    # The mug's body and its handle's three boxes; the book's one box.
    assert _num_collisions(plant, scene_graph, plant.GetBodyByName("object_0", model)) == 4
    assert _num_collisions(plant, scene_graph, plant.GetBodyByName("object_1", model)) == 1
