"""Scene variants of grasp demos (the paper's manual augmentation): edits away from the swept
region, spares parked out of view, renders that keep the target, a dense scene's piles left as
drawn and every object at its own height, the vary-grasp-demos command on sparse and dense demos
(a second attempt's skipped)."""

import json
import math

import numpy as np
import pytest

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes.policy_wiring import rgb_array
from rgb2dmp.diagrams.grasp.clutter_layout import DROP
from rgb2dmp.diagrams.grasp.dense_layout import pile_pairs
from rgb2dmp.diagrams.grasp.policies import plan_grasp
from rgb2dmp.diagrams.grasp.scene import (
    OBJECT_GAP,
    SPARE_PARKING_W,
    ClutterSceneConfig,
    draw_clutter_layout,
    make_clutter_scene,
    table_area,
    with_spare_objects,
)
from rgb2dmp.diagrams.grasp.scene_variants import (
    CLEARANCE,
    N_SPARES,
    RenderVariants,
    plan_variant,
    swept_points,
)
from rgb2dmp.diagrams.grasp.task import GraspSpec, grasp_scenario
from rgb2dmp.diagrams.station.grippers import GRIPPER_HALF_WIDTH
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.system.dmp_path import kernel_matrix
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample, write_sample

SEED = 120007
DENSE_SEED = 9001
"""A dense scene of a can with one pile, both of its objects clear of `_Swept`."""


def test_spares_are_parked_other_kinds_and_leave_the_scene_as_it_was():
    scene = make_clutter_scene(SEED)
    more = with_spare_objects(scene, 3, N_SPARES)
    assert more.objects[: len(scene.objects)] == scene.objects
    spares = more.objects[len(scene.objects) :]
    assert len(spares) == N_SPARES
    assert all(o.kind != scene.target_kind for o in spares)
    assert all(np.linalg.norm(o.pose.translation() - SPARE_PARKING_W) < 2.0 for o in spares)
    assert with_spare_objects(scene, 3, N_SPARES).sdf == more.sdf
    assert with_spare_objects(scene, 4, N_SPARES).sdf != more.sdf
    with pytest.raises(ValueError, match="n: expected"):
        with_spare_objects(scene, 3, -1)


def _Swept(scene):
    """A straight approach to the target from the robots' side, as swept_points."""
    c = scene.target.pose.translation()[:2]
    path = c[None, :] + np.linspace(-0.15, 0.0, 20)[:, None] * np.array([1.0, 0.0])
    return swept_points(path, np.zeros(len(path)))


def test_planned_edits_keep_out_of_the_swept_region_and_never_overlap():
    scene = with_spare_objects(make_clutter_scene(SEED), 3, N_SPARES)
    n_original = len(scene.objects) - N_SPARES
    swept = _Swept(scene)
    radius = {o.name: o.footprint_radius for o in scene.objects}
    x_lim, y_lim = table_area(scene)
    rng = np.random.default_rng(0)
    counts = {"remove": 0, "insert": 0, "swap": 0}
    for _ in range(30):
        layout, edits = plan_variant(scene, n_original, swept, lambda x, y: True, rng)
        assert 1 <= len(edits) <= 3
        assert layout[scene.target_name] is not None
        for edit in edits:
            counts[edit["op"]] += 1
            assert edit["object"] != scene.target_name
        on_table = {k: v for k, v in layout.items() if v is not None}
        for name, place in on_table.items():
            original = next(o for o in scene.objects if o.name == name)
            moved = not np.allclose(original.pose.translation()[:2], [place.x, place.y])
            if moved or any(e.get("spare") == name for e in edits):
                d = np.min(np.hypot(swept[:, 0] - place.x, swept[:, 1] - place.y))
                assert d - radius[name] >= GRIPPER_HALF_WIDTH + CLEARANCE - 1e-9
                assert x_lim[0] + radius[name] <= place.x <= x_lim[1] - radius[name]
                assert y_lim[0] + radius[name] <= place.y <= y_lim[1] - radius[name]
                for other, q in on_table.items():
                    if other != name:
                        gap = (
                            math.hypot(place.x - q.x, place.y - q.y) - radius[name] - radius[other]
                        )
                        assert gap >= OBJECT_GAP - 1e-9
    assert all(counts.values()), counts
    again = plan_variant(scene, n_original, swept, lambda x, y: True, np.random.default_rng(0))
    first = plan_variant(scene, n_original, swept, lambda x, y: True, np.random.default_rng(0))
    assert again[1] == first[1]


@pytest.fixture(scope="module")
def dense_scene():
    base = make_clutter_scene(DENSE_SEED, ClutterSceneConfig(clutter="dense", target_kind="can"))
    return base, with_spare_objects(base, 3, N_SPARES)


def _Plans(scene, n_original, fixed, count=30):
    """`count` plans of `scene` (every point in view, `_Swept`) from one generator."""
    swept, rng = _Swept(scene), np.random.default_rng(0)
    return [
        plan_variant(scene, n_original, swept, lambda x, y: True, rng, fixed) for _ in range(count)
    ]


def test_pile_members_are_never_edited_and_kept_clear_of(dense_scene):
    base, scene = dense_scene
    layout = draw_clutter_layout(DENSE_SEED, base.config)
    piled = base.piled
    assert piled == {layout.objects[k].name for pair in pile_pairs(layout) for k in pair}
    assert len(piled) >= 2 and make_clutter_scene(SEED).piled == frozenset()
    # Without them fixed, the plans edit a pile: the test below could fail.
    unfixed = _Plans(scene, len(base.objects), frozenset())
    assert any(e["object"] in piled for _, edits in unfixed for e in edits)
    radius = {o.name: o.footprint_radius for o in scene.objects}
    spares = [o.name for o in scene.objects[len(base.objects) :]]
    for placed, edits in _Plans(scene, len(base.objects), piled):
        assert edits and not any(e["object"] in piled for e in edits)
        for name in piled:
            X = next(o for o in base.objects if o.name == name).pose.translation()
            assert (placed[name].x, placed[name].y, placed[name].z) == tuple(X)
            for spare in (placed[s] for s in spares if placed[s] is not None):
                gap = math.hypot(spare.x - placed[name].x, spare.y - placed[name].y)
                assert gap >= radius[name] + OBJECT_GAP - 1e-9


def test_placed_objects_keep_their_heights_and_spares_stand_on_the_table(dense_scene):
    base, scene = dense_scene
    table_z = round(base.table_top_z + DROP, 6)
    heights = {o.name: o.pose.translation()[2] for o in base.objects}
    assert max(heights.values()) > table_z + 0.01  # a pile's top
    placed_spares = 0
    for placed, _ in _Plans(scene, len(base.objects), base.piled):
        for name, place in placed.items():
            if place is not None:
                assert place.z == heights.get(name, table_z), name
                placed_spares += name not in heights
    assert placed_spares > 0


def test_nothing_out_of_view_is_edited():
    scene = with_spare_objects(make_clutter_scene(SEED), 3, N_SPARES)
    layout, edits = plan_variant(
        scene,
        len(scene.objects) - N_SPARES,
        _Swept(scene),
        lambda x, y: False,
        np.random.default_rng(0),
    )
    assert edits == []


def _DemoSample(seed=SEED, kind="mug", clutter="sparse"):
    """A grasp sample of scene `seed` with the straight baseline's planned path (not executed)
    and the camera's image of the scene."""
    spec = GraspSpec(seed, kind, clutter=clutter)
    scenario = grasp_scenario(spec)
    station = MakeStation(scenario)
    info = station.info
    context = station.CreateContext()
    rgb = rgb_array(station.diagram.GetOutputPort("camera.rgb_image").Eval(context))
    base_xy = scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2]
    weights = plan_grasp("straight", info.scene, base_xy, info.X_WC, info.camera_info)
    s = np.linspace(0, 1, 50)
    path = (weights @ kernel_matrix(s, weights.shape[1])).T * [640, 480, 2 * np.pi]
    meta = {"task": "grasp", "target_kind": kind, "scene_seed": seed, "policy": "straight"}
    return rgb, path, meta


@pytest.fixture(scope="module")
def demo_set(tmp_path_factory):
    root = tmp_path_factory.mktemp("demos")
    rgb, path, meta = _DemoSample()
    reference, _ = RenderVariants(SEED, "mug", path, 0, 0)
    write_sample(root / "train" / "sim_00000", rgb, path, 10, meta, target_mask=reference[1])
    (root / "dev").mkdir()
    return root, rgb, path


def test_renders_keep_the_demo_image_and_the_target(demo_set):
    _, rgb, path = demo_set
    reference, variants = RenderVariants(SEED, "mug", path, 4, 1)
    assert np.array_equal(reference[0], rgb)  # the spares are out of view
    assert reference[1].sum() > 500
    for variant in variants:
        assert variant["edits"]
        assert not np.array_equal(variant["rgb"], rgb)  # every edit is seen
        assert np.array_equal(variant["target_mask"], reference[1])


def test_vary_grasp_demos_writes_resumes_and_refuses(demo_set, tmp_path, capsys):
    root, _, path = demo_set
    out = tmp_path / "variants"
    args = ["vary-grasp-demos", "--data", str(root), "--out", str(out), "--seed", "5"]
    assert cli.main([*args, "--min", "2", "--max", "3", "--splits", "train"]) == 0
    names = [p.name for p in list_samples(out, "train")]
    assert list_samples(out, "dev") == []  # made, not varied
    assert names[0] == "sim_00000_v00" and len(names) in (2, 3)
    sample = load_sample(out / "train" / names[-1])
    assert sample.meta["variant_of"] == "train/sim_00000" and sample.meta["edits"]
    assert np.allclose(sample.path_px, load_sample(root / "train" / "sim_00000").path_px)
    stamp = (out / "train" / names[0] / "demo.json").stat().st_mtime_ns
    assert cli.main([*args, "--min", "2", "--max", "3", "--splits", "train"]) == 0
    assert "1 demos already complete, 0 to vary" in capsys.readouterr().out
    assert (out / "train" / names[0] / "demo.json").stat().st_mtime_ns == stamp
    assert cli.main([*args[:3], "--out", str(root), "--seed", "5"]) == 2
    assert "is the demo set itself" in capsys.readouterr().err
    assert cli.main([*args, "--min", "4", "--max", "3"]) == 2
    assert "--min and --max" in capsys.readouterr().err
    assert (
        cli.main(
            ["vary-grasp-demos", "--data", str(tmp_path / "none"), "--out", str(out), "--seed", "1"]
        )
        == 2
    )
    assert "is not a folder" in capsys.readouterr().err
    unveil = tmp_path / "unveil"
    write_sample(unveil / "train" / "u", np.zeros((480, 640, 3), np.uint8), path[:, :2], 10, {})
    assert (
        cli.main(
            [
                "vary-grasp-demos",
                "--data",
                str(unveil),
                "--out",
                str(out / "u"),
                "--seed",
                "1",
                "--splits",
                "train",
            ]
        )
        == 2
    )
    assert "is not a grasp sample" in capsys.readouterr().err
    json.dumps(sample.meta)


def test_dense_demos_vary_and_a_second_attempt_is_skipped(tmp_path, capsys):
    rgb, path, meta = _DemoSample(DENSE_SEED, "can", "dense")
    meta = {**meta, "clutter": "dense", "shapes": "seen", "outcome": {"success_attempt": 1}}
    reference, variants = RenderVariants(DENSE_SEED, "can", path, 2, 5, "dense", "seen")
    assert np.array_equal(reference[0], rgb)  # rebuilt as drawn, the spares out of view
    root, out = tmp_path / "demos", tmp_path / "variants"
    write_sample(root / "train" / "first", rgb, path, 10, meta, target_mask=reference[1])
    second = {**meta, "outcome": {"success_attempt": 2}}
    write_sample(root / "train" / "second", rgb, path, 10, second, target_mask=reference[1])
    args = ["vary-grasp-demos", "--data", str(root), "--out", str(out), "--seed", "5"]
    assert cli.main([*args, "--min", "2", "--max", "2", "--splits", "train"]) == 0
    assert "1 demos of a second attempt skipped" in capsys.readouterr().out
    names = [p.name for p in list_samples(out, "train")]
    assert names == ["first_v00", "first_v01"]
    for name, variant in zip(names, variants, strict=True):
        sample = load_sample(out / "train" / name)
        assert sample.meta["clutter"] == "dense" and sample.meta["edits"] == variant["edits"]
        assert variant["edits"] and not np.array_equal(variant["rgb"], rgb)
        assert variant["target_mask"].sum() > 300
