"""The demonstrator and `rgb2dmp generate-demos`: proposals, demos end to end, replay."""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from rgb2dmp.diagrams.commands import generate_demos
from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.station.viewpoint import random_viewpoint
from rgb2dmp.diagrams.unveil.demonstrator import (
    CAMERA_SIDE_MARGIN,
    FIRST_SIDE_RULES,
    NEIGHBOUR_REACH,
    SWEEP_FAMILIES,
    CollectDemonstration,
    SweepParams,
    camera_side_angle,
    neighbour_hinge_balance,
    nominal_sweep,
    occluder_hinge,
    preferred_side,
    propose_sweep,
    sample_sweep,
)
from rgb2dmp.diagrams.unveil.demos import slot_episode
from rgb2dmp.diagrams.unveil.episode import RunUnveilEpisode
from rgb2dmp.diagrams.unveil.scene import VineSceneConfig, make_vine_scene
from rgb2dmp.diagrams.unveil.task import UnveilSpec, unveil_scenario
from rgb2dmp.diagrams.unveil.vines import make_unveil_scene
from rgb2dmp.system.pinhole import project_world_to_pixel
from rgb2dmp.system.sample_sets import dataset_hash, list_samples
from rgb2dmp.system.samples import load_sample

# The default viewpoint: 0.68 m from the vine plane, looking along +x.
X_WC = RigidTransform(
    RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])),
    [-0.68, 0.0, 1.0],
)
INTRINSICS = (615.0, 615.0, 319.5, 239.5)
TOOL_PLANE = np.array([-0.038, 0.0, 1.0])


@pytest.mark.parametrize("seed", range(12))
def test_sweeps_look_like_the_real_demos(seed):
    scene = make_vine_scene(seed)
    rng = np.random.default_rng(seed)
    stem_bottom_px = project_world_to_pixel(scene.target.bottom_W, *INTRINSICS, X_WC)
    for params in (SweepParams(side=1), SweepParams(side=-1), sample_sweep(rng, 1)):
        path_px, path_W = propose_sweep(scene, X_WC, INTRINSICS, TOOL_PLANE, params)
        assert path_px.shape == (100, 2) and path_W.shape == (100, 3)
        np.testing.assert_allclose(path_W[:, 0], TOOL_PLANE[0], atol=1e-12)
        # Starts at the bunch top by the stem, within the image.
        assert np.linalg.norm(path_px[0] - stem_bottom_px) < 30.0
        assert np.all((path_px >= 0) & (path_px < [640, 480]))
        # Sweeps sideways to its side and up, 70-200 px long, curving.
        chord = path_px[-1] - path_px[0]
        assert np.sign(chord[0]) == params.side and chord[1] < 0
        length = np.sum(np.linalg.norm(np.diff(path_px, axis=0), axis=1))
        assert 70.0 < length < 200.0
        normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
        assert np.max(np.abs((path_px - path_px[0]) @ normal)) > 0.05 * np.linalg.norm(chord)


@pytest.mark.parametrize("seed", range(6))
def test_mockup_sweeps_start_beside_the_stem_behind_it_and_turn_in_towards_the_occluders_twig(
    seed,
):
    scene = make_unveil_scene(seed, VineSceneConfig(vine="mockup"))
    rng = np.random.default_rng(seed)
    stem_bottom_px = project_world_to_pixel(scene.target.bottom_W, *INTRINSICS, X_WC)
    hinge_px = project_world_to_pixel(occluder_hinge(scene), *INTRINSICS, X_WC)
    sweeps = [nominal_sweep(1, "mockup"), nominal_sweep(-1, "mockup")]
    sweeps.append(sample_sweep(rng, 1, "mockup"))
    for params in sweeps:
        assert params.radius_ratio < 1.0
        path_px, _ = propose_sweep(scene, X_WC, INTRINSICS, TOOL_PLANE, params)
        # 2.5-4.5 cm behind the stem (away from the sweep's side), clear of the blades.
        assert 15.0 < (stem_bottom_px[0] - path_px[0, 0]) * params.side < 50.0
        assert abs(path_px[0, 1] - stem_bottom_px[1]) < 20.0
        chord = path_px[-1] - path_px[0]
        assert np.sign(chord[0]) == params.side and chord[1] < 0
        # It ends nearer the occluders' twig than it starts.
        assert np.linalg.norm(path_px[-1] - hinge_px) < np.linalg.norm(path_px[0] - hinge_px)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [103, 105, 106])
def test_the_mockups_nominal_sweep_carries_every_occluder_off_the_stem(seed):
    """Seeds whose occluders slid back over the stem when the sweep started at it."""
    scenario = unveil_scenario(UnveilSpec(seed, vine="mockup"))
    demo = CollectDemonstration(scenario, seed=0, max_tries=1)
    assert demo.accepted, f"visible fraction {demo.fractions}"
    assert demo.meta["sweep"]["start_shift"] == SWEEP_FAMILIES["mockup"].start_shift


def test_sweep_families_are_per_vine_and_an_unknown_vine_is_refused():
    assert nominal_sweep(1) == SweepParams(side=1)
    family = SWEEP_FAMILIES["mockup"]
    mockup = nominal_sweep(1, "mockup")
    assert (mockup.radius_ratio, mockup.start_shift) == (family.radius_ratio, family.start_shift)
    rng = np.random.default_rng(0)
    shifts = [sample_sweep(rng, 1, "mockup").start_shift for _ in range(50)]
    assert family.start_shifts[0] <= min(shifts) < max(shifts) <= family.start_shifts[1]
    with pytest.raises(ValueError, match="vine must be one of"):
        nominal_sweep(1, "dense")
    with pytest.raises(ValueError, match="vine must be one of"):
        sample_sweep(np.random.default_rng(0), 1, "dense")


def test_preferred_side_is_the_tool_arms_side_unless_the_camera_looks_from_it():
    scene = make_vine_scene(0)
    tool_right, tool_left = [-0.6, -0.3, 0.7], [-0.6, 0.3, 0.7]  # world -y is image right
    y = float(scene.target.bottom_W[1])
    in_front = RigidTransform(X_WC.rotation(), [-0.68, y, 1.0])  # straight in front of the stem
    assert abs(camera_side_angle(scene, in_front)) < 0.01
    assert "neighbours" in FIRST_SIDE_RULES
    for rule in ("tool", "camera"):
        assert preferred_side(scene, in_front, tool_right, rule) == 1
        assert preferred_side(scene, in_front, tool_left, rule) == -1
        assert preferred_side(scene, in_front, None, rule) in (-1, 1)
    # The camera moved 10 cm to image right (world -y): it looks from the right.
    moved = RigidTransform(X_WC.rotation(), [-0.68, y - 0.1, 1.0])
    assert camera_side_angle(scene, moved) == pytest.approx(np.arctan2(0.1, 0.68), abs=0.01)
    assert camera_side_angle(scene, moved) > CAMERA_SIDE_MARGIN
    assert preferred_side(scene, moved, tool_right) == 1
    assert preferred_side(scene, moved, tool_right, "camera") == -1
    assert preferred_side(scene, moved, tool_left, "camera") == -1
    with pytest.raises(ValueError, match="first side rule must be one of"):
        preferred_side(scene, moved, tool_right, "left")


def _WithOtherLeafHingedAt(scene, lateral_offsets):
    """The scene with its other leaves' hinges moved to these offsets (m, image right = world
    -y) from the target stem's bottom, level with it; leaves beyond the list moved 1 m away."""
    bottom = np.asarray(scene.target.bottom_W, dtype=float)
    others = iter(list(lateral_offsets))
    leaves = []
    for leaf in scene.leaves:
        if leaf.occludes != scene.target_index:
            offset = next(others, 1.0)
            leaf = dataclasses.replace(leaf, hinge_W=bottom + np.array([0.0, -offset, 0.1]))
        leaves.append(leaf)
    return dataclasses.replace(scene, leaves=leaves)


def test_rule_neighbours_sweeps_towards_nearby_leaf_hinges_else_by_the_camera():
    scene = make_vine_scene(0)
    assert any(leaf.occludes != scene.target_index for leaf in scene.leaves)
    tool_left = [-0.6, 0.3, 0.7]
    y = float(scene.target.bottom_W[1])
    moved = RigidTransform(X_WC.rotation(), [-0.68, y + 0.1, 1.0])  # looks from image left
    assert preferred_side(scene, moved, tool_left, "camera") == 1
    near = 0.5 * NEIGHBOUR_REACH
    left = _WithOtherLeafHingedAt(scene, [-near])
    assert neighbour_hinge_balance(left, moved) == -1
    assert preferred_side(left, moved, tool_left, "neighbours") == -1
    right = _WithOtherLeafHingedAt(scene, [near])
    assert neighbour_hinge_balance(right, moved) == 1
    assert preferred_side(right, moved, tool_left, "neighbours") == 1
    # Beyond the reach, or as many on either side: the rule "camera".
    for offsets in ([-1.5 * NEIGHBOUR_REACH], [-near, near]):
        even = _WithOtherLeafHingedAt(scene, offsets)
        assert neighbour_hinge_balance(even, moved) == 0
        assert preferred_side(even, moved, tool_left, "neighbours") == 1
        assert preferred_side(even, moved, [-0.6, -0.3, 0.7], "neighbours") == 1


def test_bad_sweeps_are_refused():
    with pytest.raises(ValueError, match="side"):
        SweepParams(side=0).validate()
    with pytest.raises(ValueError, match="end_angle"):
        SweepParams(end_angle=1.6).validate()
    with pytest.raises(ValueError, match="start_drop"):
        SweepParams(start_drop=0.2).validate()


def test_split_counts_and_seeds():
    assert generate_demos.split_counts(143, "93,25,25") == [93, 25, 25]
    assert generate_demos.split_counts(30, "93,25,25") == [20, 5, 5]
    assert generate_demos.split_counts(10, "0.8,0.1,0.1") == [8, 1, 1]
    assert sum(generate_demos.split_counts(7, "1,1,1")) == 7
    with pytest.raises(ValueError, match="split"):
        generate_demos.split_counts(10, "8,2")
    seeds = {generate_demos.slot_seeds(1000, 143, i, j)[0] for i in range(143) for j in range(3)}
    assert len(seeds) == 143 * 3 and min(seeds) == 1000
    assert generate_demos.slot_seeds(5, 3, 1, 0) == generate_demos.slot_seeds(5, 3, 1, 0)


def _Args(out, **kw):
    args = {
        "task": "unveil",
        "n": 2,
        "seed": 1000,
        "out": out,
        "workers": 1,
        "split": "1,1,0",
        "max_tries": 6,
        "max_scenes": 2,
        "tasks_per_worker": 10,
        "retry_failed": False,
        "ray": None,
        "viewpoint": "default",
        "background": "white",
        "first_side": "tool",
        "vine": "sparse",
        "background_images": None,
    }
    args.update(kw)
    return argparse.Namespace(**args)


@pytest.mark.slow
def test_generate_demos_end_to_end_and_each_stored_path_unveils_when_replayed(tmp_path, capsys):
    out = tmp_path / "sim"
    assert generate_demos.main(_Args(out)) == 0
    printed = capsys.readouterr().out
    assert "acceptance rate" in printed and "s per accepted demo" in printed
    summary = json.loads((out / "generation.json").read_text())
    assert summary["collected"] == 2 and summary["proposals"] >= 2
    samples = list_samples(out, "train") + list_samples(out, "dev")
    assert len(samples) == 2 and not list_samples(out, "test")

    for sample_dir in samples:
        sample = load_sample(sample_dir)
        meta = sample.meta
        assert meta["task"] == "unveil" and meta["tries"] >= 1
        assert meta["camera"]["fx"] == pytest.approx(615.0)
        assert np.asarray(meta["camera"]["X_WC"]).shape == (4, 4)
        assert meta["task_plane"]["n_W"] == [-1.0, 0.0, 0.0]
        assert meta["n_bunches"] >= 1 and meta["visible_stem_fraction"] >= 0.8
        assert sample.weights.shape == (2, 10)
        # The stored image is the camera's view before execution: the tool is out of view,
        # the leaves hang over the stem.
        scenario = load_scenario("unveil", overrides=f"{{scene_seed: {meta['scene_seed']}}}")
        replay = RunUnveilEpisode(scenario, FixedWeightsPolicy(sample.weights))
        differ = np.any(replay.image_before != sample.image, axis=2)
        assert differ.mean() < 1e-3  # the renderer may change a few pixels between runs
        assert replay.success, f"{sample.name}: {replay.visible_stem_fraction:.2f} visible"
        np.testing.assert_allclose(replay.path_px, sample.path_px, atol=1.0)

    # Resumable: a second run finds both samples complete and collects nothing.
    assert generate_demos.main(_Args(out)) == 0
    assert "2 already complete, 0 to collect" in capsys.readouterr().out
    # Deterministic: the same command into another folder writes the same bytes.
    again = tmp_path / "again"
    assert generate_demos.main(_Args(again)) == 0
    assert dataset_hash(again, generate_demos.SPLITS) == dataset_hash(out, generate_demos.SPLITS)


@pytest.mark.slow
def test_generate_demos_from_random_viewpoints(tmp_path, capsys):
    out = tmp_path / "random"
    args = _Args(out, n=1, seed=1400, split="1,0,0", viewpoint="random")
    assert generate_demos.main(args) == 0
    assert json.loads((out / "generation.json").read_text())["viewpoint"] == "random"
    (sample_dir,) = list_samples(out, "train")
    meta = load_sample(sample_dir).meta
    drawn = {k: meta["viewpoint"][k] for k in ("distance", "yaw_deg", "pitch_deg")}
    assert drawn in [dataclasses.asdict(random_viewpoint(meta["scene_seed"], k)) for k in range(8)]
    assert drawn != {"distance": 0.68, "yaw_deg": 0.0, "pitch_deg": 0.0}
    X_WC = np.asarray(meta["camera"]["X_WC"])
    assert abs(np.linalg.norm(X_WC[:3, 3] - [0.0, 0.0, 1.0]) - drawn["distance"]) < 0.05


def test_demo_backgrounds_never_use_the_success_tables_textures(tmp_path, monkeypatch):
    monkeypatch.setenv("RGB2DMP_CACHE", str(tmp_path))
    kinds = [slot_episode(1000 + i, "default", "mixed", i) for i in range(4)]
    assert [k.background for k in kinds] == ["white", "busy", "shapes", "white"]
    assert kinds[1].texture_cache_dir == str(tmp_path / "textures")
    assert kinds[0].texture_cache_dir is None
    with pytest.raises(ValueError, match="busy texture of the success table"):
        slot_episode(2, "default", "foliage", 0)
    with pytest.raises(ValueError, match="--background must be one of"):
        slot_episode(1000, "default", "busy", 0)
    scenario = unveil_scenario(kinds[1])
    assert scenario.scene_config.texture_cache_dir == str(tmp_path / "textures")


@pytest.mark.slow
def test_generate_demos_on_a_textured_background(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("RGB2DMP_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "shapes"
    args = _Args(out, n=1, seed=1000, split="1,0,0", background="shapes", first_side="camera")
    assert generate_demos.main(args) == 0
    summary = json.loads((out / "generation.json").read_text())
    assert summary["background"] == "shapes" and summary["first_side"] == "camera"
    (sample_dir,) = list_samples(out, "train")
    sample = load_sample(sample_dir)
    assert sample.meta["background"] == "shapes" and sample.meta["first_side"] == "camera"
    assert sample.meta["texture"] == f"shapes_{sample.meta['scene_seed']}.png"
    assert (tmp_path / "cache" / "textures" / sample.meta["texture"]).is_file()
    assert sample.image[-40:].std() > 25.0  # the board below the bunches is not plain white
