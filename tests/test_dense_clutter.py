"""The dense clutter family: the sparse scenes stay byte for byte, a dense target is touched and
surrounded with taller neighbours and piles, nothing overlaps, the scenes come to rest, seen
and unseen shapes never mix, the grasp commands take --clutter and --shapes, and the station's
label image gives each dense object its own label."""

from __future__ import annotations

import argparse
import dataclasses
import hashlib

import numpy as np
import pytest
from helpers import refused_line
from pydrake.math import RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from rgb2dmp.diagrams.commands import episodes, generate_demos
from rgb2dmp.diagrams.commands import vary_grasp_demos as vary
from rgb2dmp.diagrams.grasp import everyday_shapes, segmentation_data
from rgb2dmp.diagrams.grasp.clutter_layout import DROP, placement_area
from rgb2dmp.diagrams.grasp.demos import GraspDemos
from rgb2dmp.diagrams.grasp.dense_layout import (
    CONTACT_GAP,
    DENSE_NUM_OBJECTS,
    MIN_CONTACTS,
    MIN_SURROUND,
    PILE_MARGIN,
    SURROUND_REACH,
    footprint_gap,
    pile_pairs,
    placed_footprint,
    surround_fraction,
)
from rgb2dmp.diagrams.grasp.everyday_shapes import (
    BOOK_MODULUS_RANGE,
    HELD_OUT_BANDS,
    MODULUS_RANGE,
    SCALE_RANGE,
    EverydayShape,
    in_held_out_band,
)
from rgb2dmp.diagrams.grasp.object_library import family_model
from rgb2dmp.diagrams.grasp.policies import plan_grasp
from rgb2dmp.diagrams.grasp.scene import (
    AddClutterScene,
    ClutterSceneConfig,
    draw_clutter_layout,
    make_clutter_scene,
    with_spare_objects,
)
from rgb2dmp.diagrams.grasp.shape_families import FAMILIES
from rgb2dmp.diagrams.grasp.task import GraspSpec, GraspTask, grasp_scenario, scene_record
from rgb2dmp.diagrams.station.camera import BodyLabel
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.learned.segmentation_dataset import write_segmentation_sample
from rgb2dmp.learned.segmenter import CLASSES
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import write_sample

DENSE = ClutterSceneConfig(clutter="dense")
UNSEEN = ClutterSceneConfig(clutter="dense", shapes="unseen")

SPARSE_SDF_SHA256 = {
    0: "29775cdf92ee8ef2ae85399d473e303ff8b85a2199ddb8bed4d13317230f6752",
    1: "76802c8924c889f050fe5c2f9d95cf05da50928fa183bd4626e4954569ad81c2",
    7: "a6772daa0f3f758670440739ae98e050caf99a86816913e7349b6d350d3b7819",
    5003: "2bd1de84010ffd728241335ae7fd1848166a78a1aac484749bc138715f940334",
    9123: "122861be04208a241aed89ca8f1db16ea726939460675990cf159923a1b0ab88",
}
"""The SHA-256 of the sparse scenes' SDF before the dense family came."""


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def test_sparse_scenes_are_byte_for_byte_those_of_before_the_dense_family():
    for seed, digest in SPARSE_SDF_SHA256.items():
        assert _sha(make_clutter_scene(seed).sdf) == digest, seed
    box = make_clutter_scene(11, ClutterSceneConfig(target_kind="box"))
    assert _sha(box.sdf) == "e2322b17a8f02ed922974932bba64872d68df94f07d18b6cfda37d2a0d0ddc3f"
    spares = with_spare_objects(make_clutter_scene(3), 44, 3)
    assert _sha(spares.sdf) == "5e90a7d4577d2d262d239d85ad4d80317e8d94ac9bb8377e585377bc001bcf9d"
    assert ClutterSceneConfig().clutter == "sparse" and ClutterSceneConfig().shapes == "seen"


@pytest.fixture(scope="module")
def dense_layouts():
    return {(shapes, seed): draw_clutter_layout(seed, config) for shapes, config in
            (("seen", DENSE), ("unseen", UNSEEN)) for seed in range(6)}  # fmt: skip


def test_a_dense_target_is_touched_and_surrounded_with_a_taller_neighbour(dense_layouts):
    for (shapes, seed), layout in dense_layouts.items():
        objects = layout.objects
        assert DENSE_NUM_OBJECTS[0] <= len(objects) <= DENSE_NUM_OBJECTS[1]
        target = objects[0]
        assert [o.shape.kind for o in objects].count(target.shape.kind) == 1
        assert all(isinstance(o.shape, EverydayShape) for o in objects)
        surround, contacts = surround_fraction(layout)
        assert contacts >= MIN_CONTACTS and surround >= MIN_SURROUND, (shapes, seed)
        footprints = [placed_footprint(o.shape, o.pose[0], o.pose[1], o.pose[3]) for o in objects]
        near = [
            o
            for o, f in zip(objects[1:], footprints[1:], strict=True)
            if footprint_gap(footprints[0], f) <= SURROUND_REACH
        ]
        assert any(o.shape.height > target.shape.height for o in near), (shapes, seed)
    # Without neighbours the target is surrounded in no direction.
    alone = dataclasses.replace(layout, objects=layout.objects[:1])
    assert surround_fraction(alone) == (0.0, 0)


def test_dense_footprints_never_overlap_and_piles_stand_inside_their_base(dense_layouts):
    piles = 0
    for (_, seed), layout in dense_layouts.items():
        top_z = layout.table.top_z
        x_lim, y_lim = placement_area(layout.table.centre_x)
        footprints = [
            placed_footprint(o.shape, o.pose[0], o.pose[1], o.pose[3]) for o in layout.objects
        ]
        pairs = pile_pairs(layout)
        tops = {t for _, t in pairs}
        standing = [k for k in range(len(layout.objects)) if k not in tops]
        for k in standing:
            assert layout.objects[k].pose[2] == pytest.approx(top_z + DROP)
            points = np.vstack(footprints[k])
            assert x_lim[0] <= points[:, 0].min() and points[:, 0].max() <= x_lim[1]
            assert y_lim[0] <= points[:, 1].min() and points[:, 1].max() <= y_lim[1]
            for j in standing:
                if j < k:
                    assert footprint_gap(footprints[j], footprints[k]) >= 0.0, (seed, j, k)
        gaps = [footprint_gap(footprints[0], footprints[k]) for k in standing[1:]]
        assert min(gaps) >= CONTACT_GAP[0] - 1e-4 and sorted(gaps)[MIN_CONTACTS - 1] <= 0.0041
        for base, top in pairs:
            b, t = layout.objects[base], layout.objects[top]
            assert b.shape.kind in ("box", "book") and base not in tops and top > 0
            assert t.pose[2] == pytest.approx(b.pose[2] + b.shape.height + DROP, abs=2e-6)
            # The top's footprint, in the base's frame, lies PILE_MARGIN inside its top face.
            c, s = np.cos(b.pose[3]), np.sin(b.pose[3])
            local = (np.vstack(footprints[top]) - b.pose[:2]) @ np.array([[c, -s], [s, c]])
            half = np.array(b.shape.dims["size"][:2]) / 2
            assert np.all(np.abs(local) <= half - PILE_MARGIN + 1e-5), (seed, base, top)
        piles += len(pairs)
    assert piles >= len(dense_layouts)  # most scenes hold a pile, some two


def test_dense_scenes_are_a_function_of_the_seed(dense_layouts):
    assert draw_clutter_layout(3, DENSE) == dense_layouts[("seen", 3)]
    assert make_clutter_scene(3, DENSE).sdf == make_clutter_scene(3, DENSE).sdf
    assert make_clutter_scene(3, DENSE).sdf != make_clutter_scene(4, DENSE).sdf
    scene = make_clutter_scene(2, dataclasses.replace(DENSE, target_kind="box"))
    assert scene.target_kind == "box" and scene.target.dims["size"][2] == scene.target.height
    assert "<drake:compliant_hydroelastic/>" in scene.sdf and "everyday" in scene.sdf


def test_seen_scenes_hold_no_held_out_shape_and_unseen_scenes_only_held_out_ones(dense_layouts):
    for (shapes, seed), layout in dense_layouts.items():
        for o in layout.objects:
            held_out = shapes == "unseen"
            assert in_held_out_band(o.shape.kind, o.shape.dims) == held_out, (seed, o.name)
            assert [f for f in FAMILIES if f.name == o.shape.family][0].held_out == held_out
        scene = with_spare_objects(make_clutter_scene(seed, UNSEEN), 5, 4)
        assert all(in_held_out_band(o.kind, o.dims) for o in scene.objects[-4:])
    # Every family lies inside or outside its band at every scale, as it is marked.
    for f in FAMILIES:
        model = family_model(f.name)
        for scale in SCALE_RANGE:
            dims = {
                k: tuple(scale * x for x in v) if isinstance(v, tuple) else scale * v
                for k, v in model.dims.items()
            }
            assert HELD_OUT_BANDS[f.kind][1](dims) == f.held_out, (f.name, scale)


def _settled(scene, seconds: float = 1.0):
    """Simulates `scene` alone (the grasp station's contact settings) for `seconds`; returns
    the plant, its context and the scene's model instance."""
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=0.005,
        discrete_contact_approximation="sap",
        contact_model="hydroelastic_with_fallback",
    )
    plant, _ = AddMultibodyPlant(config, builder)
    instance = AddClutterScene(plant, scene)
    plant.Finalize()
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(seconds)
    return plant, plant.GetMyContextFromRoot(simulator.get_context()), instance


def _peak_pressure(results) -> float:
    peak = 0.0
    for i in range(results.num_hydroelastic_contacts()):
        surface = results.hydroelastic_contact_info(i).contact_surface()
        if surface.is_triangle():
            field, mesh = surface.tri_e_MN(), surface.tri_mesh_W()
        else:
            field, mesh = surface.poly_e_MN(), surface.poly_mesh_W()
        peak = max([peak] + [field.EvaluateAtVertex(v) for v in range(mesh.num_vertices())])
    return peak


@pytest.mark.parametrize("seed, config", [(0, DENSE), (7, DENSE), (3, UNSEEN)])
def test_dense_scenes_come_to_rest_without_moving_or_penetrating(seed, config):
    scene = make_clutter_scene(seed, config)
    plant, context, instance = _settled(scene)
    for o in scene.objects:
        X_WO = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(o.name, instance))
        moved = np.linalg.norm(X_WO.translation() - o.pose.translation())
        turned = RotationMatrix(o.pose.rotation().inverse() @ X_WO.rotation()).ToAngleAxis()
        assert moved < 0.01 and np.degrees(turned.angle()) < 10.0, (o.name, o.kind, moved)
    results = plant.get_contact_results_output_port().Eval(context)
    # Resting contact: under a tenth of the stiffest modulus (a deep overlap reaches a good
    # part of it), and no point contact at all (every pair is hydroelastic).
    assert _peak_pressure(results) < 2e5 and results.num_point_pair_contacts() == 0
    assert results.num_hydroelastic_contacts() >= len(scene.objects)


def _book_travel(monkeypatch, modulus_range) -> float:
    """How far (m) the notebook of dense scene 130133 (its target a can) travels in 2 s alone
    on the table with book moduli drawn from `modulus_range`."""
    monkeypatch.setattr(everyday_shapes, "BOOK_MODULUS_RANGE", modulus_range)
    scene = make_clutter_scene(130133, ClutterSceneConfig(clutter="dense", target_kind="can"))
    (book,) = [o for o in scene.objects if o.name == "object_11"]
    modulus = float(book.link_body.split("<drake:hydroelastic_modulus>")[1].split("<")[0])
    assert book.kind == "book" and modulus_range[0] <= modulus <= modulus_range[1]
    plant, context, instance = _settled(scene, 2.0)
    X_WO = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(book.name, instance))
    return float(np.linalg.norm(X_WO.translation() - book.pose.translation()))


def test_a_thin_book_rests_on_the_table_at_its_soft_modulus_and_hops_off_at_the_others(
    monkeypatch,
):
    assert _book_travel(monkeypatch, BOOK_MODULUS_RANGE) < 0.002
    # Drawn from the other objects' range, the same draw gives 1.9e6 Pa: it hops and spins up.
    assert _book_travel(monkeypatch, MODULUS_RANGE) > 0.05


def test_bad_clutter_and_shapes_are_refused_naming_the_field_or_option(capsys):
    with pytest.raises(ValueError, match="clutter"):
        make_clutter_scene(0, ClutterSceneConfig(clutter="thick"))
    with pytest.raises(ValueError, match="shapes"):
        make_clutter_scene(0, ClutterSceneConfig(shapes="unseen"))  # sparse has no held-out set
    with pytest.raises(ValueError, match="shapes"):
        make_clutter_scene(0, ClutterSceneConfig(clutter="dense", shapes="new"))
    with pytest.raises(InputError, match="--clutter must be one of"):
        GraspSpec(0, "mug", clutter="thick").validate()
    with pytest.raises(InputError, match="--shapes unseen are shapes of the dense clutter"):
        GraspSpec(0, "mug", shapes="unseen").validate()
    base = ["episodes", "--task", "grasp", "--policy", "straight", "--seeds", "9000:9001"]
    assert "--clutter must be one of ['sparse', 'dense']" in refused_line(
        capsys, [*base, "--clutter", "thick"]
    )
    assert "--shapes must be one of ['seen', 'unseen']" in refused_line(
        capsys, [*base, "--clutter", "dense", "--shapes", "all"]
    )


def _parsed(command, argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    return parser.parse_args(argv)


def test_the_grasp_commands_take_the_clutter_and_shapes_into_specs_settings_and_records():
    args = _parsed(episodes, ["--task", "grasp", "--policy", "straight", "--seeds", "9000:9002"])
    task = GraspTask()
    assert {s.clutter for s in task.specs(range(9000, 9002), args)} == {"sparse"}
    args = _parsed(
        episodes,
        ["--task", "grasp", "--policy", "straight", "--seeds", "9000:9002", "--clutter", "dense",
         "--shapes", "unseen"],
    )  # fmt: skip
    specs = task.specs(range(9000, 9002), args)
    assert [(s.clutter, s.shapes) for s in specs] == [("dense", "unseen")] * 2
    config = grasp_scenario(specs[0]).scene_config
    assert (config.clutter, config.shapes, config.target_kind) == ("dense", "unseen", "mug")
    assert task.settings(args)["clutter"] == "dense" and task.settings(args)["shapes"] == "unseen"
    assert scene_record(specs[0]) == {"clutter": "dense", "shapes": "unseen"}
    demo_args = _parsed(generate_demos, ["--n", "2", "--seed", "120000", "--out", "x"])
    assert GraspDemos().settings(demo_args) == {
        "clutter": "sparse",
        "shapes": "seen",
        "attempts": 1,
    }
    demo_args = _parsed(
        generate_demos,
        ["--n", "2", "--seed", "120000", "--out", "x", "--clutter", "dense", "--attempts", "2"],
    )
    assert GraspDemos().settings(demo_args) == {"clutter": "dense", "shapes": "seen", "attempts": 2}
    demo_args.attempts = 3
    with pytest.raises(InputError, match=r"--attempts must be one of \[1, 2\]; got 3"):
        GraspDemos().settings(demo_args)
    demo_args.attempts, demo_args.shapes = 1, "odd"
    with pytest.raises(InputError, match="--shapes"):
        GraspDemos().settings(demo_args)


def test_generate_segmentation_resumes_only_samples_of_its_own_clutter(tmp_path):
    split, seed = "test", 103398
    record = {"seed": seed, "objects": [], "classes": list(CLASSES), "clutter": "sparse"}
    zeros = np.zeros((480, 640), np.uint8)
    folder = segmentation_data.sample_dir(tmp_path, split, seed)
    write_segmentation_sample(folder, np.zeros((480, 640, 3), np.uint8), zeros, zeros, record)
    parser = argparse.ArgumentParser()
    segmentation_data.add_arguments(parser)
    argv = ["--split", split, "--n", "1", "--seed", str(seed), "--out", str(tmp_path)]
    with pytest.raises(InputError, match="rendered with --clutter sparse --shapes seen"):
        segmentation_data.main(parser.parse_args([*argv, "--clutter", "dense"]))
    with pytest.raises(InputError, match="--clutter must be one of"):
        segmentation_data.main(parser.parse_args([*argv, "--clutter", "loose"]))
    assert segmentation_data.main(parser.parse_args(argv)) == 0  # complete: nothing to render


def test_vary_grasp_demos_refuses_a_demo_of_no_known_clutter_or_shape_set(tmp_path):
    path = np.column_stack([np.linspace(100, 300, 100), np.full(100, 240.0), np.zeros(100)])
    args = _parsed(
        vary, ["--data", str(tmp_path / "demos"), "--out", str(tmp_path / "v"), "--seed", "1"]
    )
    for scene in ({"clutter": "thick"}, {"clutter": "sparse", "shapes": "unseen"}):
        meta = {"task": "grasp", "scene_seed": 120000, "target_kind": "mug", **scene}
        write_sample(
            tmp_path / "demos" / "train" / "grasp_0000",
            np.zeros((480, 640, 3), np.uint8),
            path,
            meta=meta,
            target_mask=np.ones((480, 640), bool),
            overwrite=True,
        )
        with pytest.raises(InputError, match="grasp_0000: meta.clutter and meta.shapes must name"):
            vary.main(args)
    assert not (tmp_path / "v").exists()


def test_the_station_labels_each_dense_object_and_the_policies_plan_on_it():
    seed = 9001
    spec = GraspSpec(seed, "can", clutter="dense")
    station = MakeStation(grasp_scenario(spec))
    info = station.info
    scene = info.scene
    assert scene.config.clutter == "dense" and scene.target_kind == "can"
    context = station.CreateContext()
    camera = info.scenario.camera.name
    label = station.diagram.GetOutputPort(f"{camera}.label_image").Eval(context).data[:, :, 0]
    labels = {
        o.name: BodyLabel(info.plant, info.plant.GetBodyByName(o.name, info.scene_instance))
        for o in scene.objects
    }
    assert len(set(labels.values())) == len(scene.objects)  # one label an object
    seen = set(np.unique(label))
    assert labels[scene.target_name] in seen and (label == labels[scene.target_name]).sum() > 500
    assert sum(v in seen for v in labels.values()) >= 8
    base_xy = grasp_scenario(spec).tool_arm.X_WB.GetDeterministicValue().translation()[:2]
    for policy in ("straight", "demonstrator"):
        weights = plan_grasp(policy, scene, base_xy, info.X_WC, info.camera_info)
        # The path lies in the image (x / width, y / height in [0, 1]) and ends on the target.
        path = decode(weights, np.linspace(0.0, 1.0, 200))[:2]
        assert np.all((path >= 0) & (path <= 1)), policy
        path_px = path.T * [info.camera_info.width(), info.camera_info.height()]
        labels_on_path = label[path_px[:, 1].astype(int), path_px[:, 0].astype(int)]
        assert labels[scene.target_name] in labels_on_path, policy
