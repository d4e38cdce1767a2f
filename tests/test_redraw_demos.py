"""`rgb2dmp redraw-demos`: a demo set's paths redrawn from each demo's recorded ground truth."""

import argparse
import dataclasses
import json

import numpy as np
import pytest
from pydrake.math import RigidTransform

from rgb2dmp.diagrams.commands import generate_demos, redraw_demos
from rgb2dmp.diagrams.unveil.demonstrator import FIRST_SIDE_RULES, nominal_sweep, propose_sweep
from rgb2dmp.diagrams.unveil.scene import VineSceneConfig
from rgb2dmp.diagrams.unveil.vines import make_unveil_scene
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample


@pytest.fixture(scope="module")
def demo_set(tmp_path_factory):
    """One simulated random-view demo (train) and one default-view demo (dev)."""
    out = tmp_path_factory.mktemp("demos") / "sim"
    args = argparse.Namespace(
        task="unveil",
        n=2,
        seed=1000,
        out=out,
        workers=1,
        split="1,1,0",
        max_tries=6,
        max_scenes=2,
        tasks_per_worker=10,
        retry_failed=False,
        ray=None,
        viewpoint="random",
        background="white",
        first_side="camera",
        vine="sparse",
        background_images=None,
    )
    assert generate_demos.main(args) == 0
    return out


def _Args(data, out, first_side="tool", workers=1):
    return argparse.Namespace(data=data, out=out, workers=workers, first_side=first_side)


@pytest.mark.slow
def test_first_side_rule_copies_samples_on_its_side_and_redraws_the_others(demo_set, tmp_path):
    flipped = 0
    for rule in ("tool", "camera", "neighbours"):
        out = tmp_path / rule
        assert redraw_demos.main(_Args(demo_set, out, first_side=rule)) == 0
        for split in ("train", "dev"):
            (before_dir,) = list_samples(demo_set, split)
            (after_dir,) = list_samples(out, split)
            before, after = load_sample(before_dir), load_sample(after_dir)
            side = redraw_demos.rule_side(before.meta, rule)
            assert after.meta["sweep"]["side"] == side
            np.testing.assert_array_equal(after.image, before.image)
            if rule == "neighbours":
                assert after.meta.pop("neighbour_balance") == redraw_demos.recorded_balance(
                    before.meta
                )
            else:
                assert "neighbour_balance" not in after.meta
            if side == before.meta["sweep"]["side"]:
                assert (after_dir / "rgb.png").read_bytes() == (before_dir / "rgb.png").read_bytes()
                if rule == "neighbours":  # the same demo, its meta with the balance added
                    assert after.meta == before.meta
                    np.testing.assert_array_equal(after.path_px, before.path_px)
                    np.testing.assert_array_equal(after.weights, before.weights)
                else:
                    assert (after_dir / "demo.json").read_bytes() == (
                        before_dir / "demo.json"
                    ).read_bytes()
                continue
            flipped += 1
            assert after.meta["redrawn"]["first_side"] == rule
            assert after.meta["redrawn"]["executed"] is False
            # The new path sweeps to the other side of its start.
            old_dx = before.path_px[-1, 0] - before.path_px[0, 0]
            new_dx = after.path_px[-1, 0] - after.path_px[0, 0]
            assert np.sign(new_dx) == side == -np.sign(old_dx)
    assert flipped  # some rule disagrees with the demos' own (rule "camera" first, retries)


@pytest.mark.slow
def test_a_meta_that_does_not_reproduce_its_path_fails_naming_the_sample(demo_set, tmp_path):
    # A sample that some rule moves to its other side (so it is redrawn, not copied).
    split, rule = next(
        (split, rule)
        for split in ("train", "dev")
        for rule in FIRST_SIDE_RULES
        if redraw_demos.rule_side(load_sample(list_samples(demo_set, split)[0]).meta, rule)
        != load_sample(list_samples(demo_set, split)[0]).meta["sweep"]["side"]
    )
    (sample_dir,) = list_samples(demo_set, split)
    bad = tmp_path / "bad" / split / sample_dir.name
    bad.mkdir(parents=True)
    (bad / "rgb.png").write_bytes((sample_dir / "rgb.png").read_bytes())
    demo = json.loads((sample_dir / "demo.json").read_text())
    demo["meta"]["sweep"]["start_drop"] += 0.01  # 1 cm lower than the path recorded
    (bad / "demo.json").write_text(json.dumps(demo))
    with pytest.raises(InputError, match=rf"{sample_dir.name}.*px off the recorded path"):
        redraw_demos.main(_Args(tmp_path / "bad", tmp_path / "out", rule))
    del demo["meta"]["camera"]
    (bad / "demo.json").write_text(json.dumps(demo))
    with pytest.raises(InputError, match="meta has no 'camera'"):
        redraw_demos.main(_Args(tmp_path / "bad", tmp_path / "out2", rule))


def test_bad_arguments_are_refused(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "exists").mkdir()
    with pytest.raises(InputError, match="exists; redraw into a new folder"):
        redraw_demos.main(_Args(tmp_path / "data", tmp_path / "exists"))
    with pytest.raises(InputError, match="is not a folder"):
        redraw_demos.main(_Args(tmp_path / "missing", tmp_path / "y"))
    with pytest.raises(InputError, match="has no samples"):
        redraw_demos.main(_Args(tmp_path / "data", tmp_path / "y"))
    with pytest.raises(InputError, match="--workers"):
        redraw_demos.main(_Args(tmp_path / "data", tmp_path / "y", workers=0))
    with pytest.raises(InputError, match="--first-side"):
        redraw_demos.main(_Args(tmp_path / "data", tmp_path / "y", first_side="left"))


def test_a_mockup_demo_is_redrawn_in_its_own_vine_and_an_unknown_vine_is_refused():
    scene = make_unveil_scene(3, VineSceneConfig(vine="mockup"))
    X_WC = np.array(
        [[0.0, 0.0, 1.0, -0.68], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.0], [0, 0, 0, 1.0]]
    )
    camera = {"fx": 615.0, "fy": 615.0, "cx": 319.5, "cy": 239.5, "X_WC": X_WC.tolist()}
    plane = [-0.038, 0.0, 1.0]
    sweep = nominal_sweep(1, "mockup")
    path, _ = propose_sweep(scene, RigidTransform(X_WC), (615.0, 615.0, 319.5, 239.5), plane, sweep)
    meta = {"scene_seed": 3, "camera": camera, "tool_plane_p_WP": plane, "vine": "mockup"}
    meta["sweep"] = dataclasses.asdict(sweep)
    (redrawn,) = redraw_demos.redraw_paths(meta, [sweep])
    np.testing.assert_allclose(redrawn, path, atol=1e-9)
    # A meta without a vine is a sparse-vine demo: another scene, another path.
    (sparse,) = redraw_demos.redraw_paths({k: v for k, v in meta.items() if k != "vine"}, [sweep])
    assert np.max(np.abs(sparse - path)) > 5.0
    with pytest.raises(InputError, match="meta vine 'dense' is not one of"):
        redraw_demos.redraw_paths({**meta, "vine": "dense"}, [sweep])
