"""Scene variants of grasp demos (the paper's manual augmentation): edits away from the swept
region, spares parked out of view, renders that keep the target, the vary-grasp-demos command."""

import json
import math

import numpy as np
import pytest

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes.policy_wiring import rgb_array
from rgb2dmp.diagrams.grasp.policies import plan_grasp
from rgb2dmp.diagrams.grasp.scene import (
    OBJECT_GAP,
    SPARE_PARKING_W,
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


def _DemoSample():
    """A grasp sample of scene SEED with the straight baseline's planned path (not executed)
    and the camera's image of the scene."""
    spec = GraspSpec(SEED, "mug")
    scenario = grasp_scenario(spec)
    station = MakeStation(scenario)
    info = station.info
    context = station.CreateContext()
    rgb = rgb_array(station.diagram.GetOutputPort("camera.rgb_image").Eval(context))
    base_xy = scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2]
    weights = plan_grasp("straight", info.scene, base_xy, info.X_WC, info.camera_info)
    s = np.linspace(0, 1, 50)
    path = (weights @ kernel_matrix(s, weights.shape[1])).T * [640, 480, 2 * np.pi]
    meta = {"task": "grasp", "target_kind": "mug", "scene_seed": SEED, "policy": "straight"}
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
