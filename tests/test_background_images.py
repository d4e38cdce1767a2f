"""``--background-images DIR``: the user's photographs behind the vine, one picked by the scene
seed, converted into the texture cache; refused folders and options in one line, unusable files
named once; and the benchmark that gathers photographs from installed packages."""

import argparse
import importlib.util
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import ROOT

from rgb2dmp.diagrams.commands import cli, episodes, generate_demos
from rgb2dmp.diagrams.unveil.backgrounds import (
    TEXTURE_SIZE,
    photo_files,
    photo_texture,
    photo_texture_path,
    pick_photo,
)
from rgb2dmp.diagrams.unveil.demos import UnveilDemos
from rgb2dmp.diagrams.unveil.scene import VineSceneConfig, draw_vine_layout, make_vine_scene
from rgb2dmp.diagrams.unveil.task import (
    UnveilSpec,
    UnveilTask,
    checked_background_images,
    scene_record,
    unveil_scenario,
)
from rgb2dmp.system.errors import InputError


def _photo(path, seed: int, hw=(90, 120)) -> None:
    image = np.random.default_rng(seed).integers(0, 256, (*hw, 3), dtype=np.uint8)
    assert cv2.imwrite(str(path), image)


@pytest.fixture
def photos(tmp_path):
    """A folder of four usable photographs, a tiny one, a broken JPEG and a text file."""
    folder = tmp_path / "photos"
    folder.mkdir()
    for i, name in enumerate(("d.png", "a.jpg", "c.JPEG", "b.png")):
        _photo(folder / name, i)
    _photo(folder / "tiny.png", 9, (40, 200))
    (folder / "broken.jpg").write_bytes(b"not a jpeg")
    (folder / "notes.txt").write_text("taken in May")
    (folder / ".hidden.png").write_bytes(b"")
    (folder / "sub").mkdir()
    return folder


def _episode_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    episodes.add_arguments(parser)
    return parser.parse_args(["--policy", "demonstrator-tool", "--seeds", "7000:7010", *argv])


def test_the_usable_photographs_are_listed_by_name_and_the_others_named(photos):
    usable, skipped = photo_files(photos)
    assert [p.name for p in usable] == ["a.jpg", "b.png", "c.JPEG", "d.png"]
    assert skipped == ["broken.jpg", "notes.txt", "tiny.png"]


def test_the_photo_pick_is_deterministic_and_differs_across_seeds(photos):
    picks = [pick_photo(photos, seed).name for seed in range(40)]
    assert picks == [pick_photo(photos, seed).name for seed in range(40)]
    assert set(picks) == {"a.jpg", "b.png", "c.JPEG", "d.png"}


def test_a_photograph_is_centre_cropped_to_the_board_and_resized():
    image = np.zeros((100, 300, 3), np.uint8)
    image[:, 90:210] = 255  # the centre 120 px: the board's 1.2 : 1 of a 100 px high image
    texture = photo_texture(image)
    assert texture.shape == (*TEXTURE_SIZE, 3)
    assert texture[:, 5:-5].min() == 255
    tall = np.zeros((900, 120, 3), np.uint8)
    tall[400:500] = 255  # the centre 100 rows: 120 : 100 as the size asked for
    assert photo_texture(tall, (100, 120)).min() == 255


def test_photo_textures_are_keyed_by_content_and_never_rewritten(photos, tmp_path):
    cache = tmp_path / "cache"
    first = photo_texture_path(photos / "a.jpg", cache)
    size = (photos / "a.jpg").stat().st_size
    assert first.parent == cache.resolve() and first.name.startswith("photo_")
    assert first.name.endswith(f"_{size}_{TEXTURE_SIZE[1]}x{TEXTURE_SIZE[0]}.png")
    os.utime(first, (1, 1))
    assert photo_texture_path(photos / "a.jpg", cache) == first and first.stat().st_mtime == 1
    assert cv2.imread(str(first)).shape == (*TEXTURE_SIZE, 3)
    # Another photograph under the same file name gets its own texture.
    other = tmp_path / "other"
    other.mkdir()
    _photo(other / "a.jpg", 7)
    assert photo_texture_path(other / "a.jpg", cache) != first
    assert not [p.name for p in cache.iterdir() if p.name.startswith(".")]  # no temporary left


def test_the_photo_scene_points_its_board_at_the_photo_and_keeps_the_white_vine(photos, tmp_path):
    config = VineSceneConfig(
        background="photo", background_images=str(photos), texture_cache_dir=str(tmp_path)
    )
    scene = make_vine_scene(12, config)
    assert scene.background == "photo"
    assert scene.texture_path == str(photo_texture_path(pick_photo(photos, 12), tmp_path))
    assert Path(scene.texture_path).as_uri() in scene.sdf
    white = draw_vine_layout(12, VineSceneConfig())
    photo = draw_vine_layout(12, config)
    assert photo.bunches == white.bunches and photo.leaves == white.leaves


def test_episodes_background_images_reach_the_spec_scene_settings_and_records(photos, capsys):
    args = _episode_args(["--background-images", str(photos)])
    task = UnveilTask()
    specs = task.specs(range(7000, 7003), args)
    warning = capsys.readouterr().err.splitlines()
    assert len(warning) == 1 and warning[0].startswith("warning: --background-images")
    assert "broken.jpg, notes.txt, tiny.png" in warning[0]
    assert all(s.background == "photo" and s.background_images == str(photos) for s in specs)
    scene_config = unveil_scenario(specs[0]).scene_config
    assert scene_config.background == "photo"
    assert scene_config.background_images == str(photos)
    settings = task.settings(args)
    assert settings["background"] == "photo" and settings["background_images"] == str(photos)
    record = scene_record(specs[1])
    assert record["background_image"] == pick_photo(photos, 7001).name


def test_generate_demos_stays_procedural_unless_asked_and_then_records_the_photos(photos):
    parser = argparse.ArgumentParser()
    generate_demos.add_arguments(parser)
    demos = UnveilDemos()
    plain = demos.settings(parser.parse_args(["--n", "1", "--seed", "1000", "--out", "x"]))
    assert plain["background"] == "white" and plain["background_images"] is None
    argv = ["--n", "1", "--seed", "1000", "--out", "x", "--background-images", str(photos)]
    asked = demos.settings(parser.parse_args(argv))
    assert asked["background_images"] == str(photos)


def test_photographs_and_another_background_are_refused_together(photos):
    with pytest.raises(InputError, match="--background-images puts photographs where"):
        checked_background_images(
            _episode_args(["--background", "busy", "--background-images", str(photos)])
        )
    with pytest.raises(InputError, match="^background_images: expected a folder"):
        UnveilSpec(1, background="photo").validate()
    with pytest.raises(ValueError, match="^background_images: expected a folder"):
        VineSceneConfig(background="white", background_images=str(photos)).validate()


@pytest.mark.parametrize("folder", ["missing", "empty", "unusable"])
def test_a_folder_without_usable_photographs_is_one_line_naming_the_option(
    folder, tmp_path, capsys
):
    path = tmp_path / folder
    if folder != "missing":
        path.mkdir()
    if folder == "unusable":
        (path / "broken.png").write_bytes(b"\x89PNG broken")
    out = tmp_path / "out"
    argv = ["episodes", "--task", "unveil", "--policy", "demonstrator-tool", "--seeds", "7000:7001"]
    assert cli.main([*argv, "--background-images", str(path), "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"rgb2dmp episodes: error: --background-images {path} ")
    assert not out.exists()


def test_generate_demos_refuses_a_bad_photo_folder_before_any_work(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["generate-demos", "--n", "1", "--seed", "1000", "--out", str(out)]
    assert cli.main([*argv, "--background-images", str(tmp_path / "missing")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "--background-images" in line and "is not a folder" in line
    assert not out.exists()


def test_the_photo_benchmark_gathers_usable_photographs_of_installed_packages(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "photo_backgrounds", ROOT / "benchmarks" / "photo_backgrounds.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "photos"
    assert module.main(["--out", str(out)]) == 0
    counts = module.copy_photographs(out)  # again: the same files are kept
    usable, skipped = photo_files(out)
    assert counts["matplotlib"] == 1 and skipped == []
    assert len(usable) == sum(counts.values())
    if importlib.util.find_spec("skimage") is not None:
        assert counts["skimage"] == len(module.PHOTOGRAPHS["skimage"][1])
