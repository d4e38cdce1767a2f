"""``--vine`` of the unveil task's episodes, generate-demos and annotate: the option reaches
each command's scene config and its records, and a bad value is refused in one line."""

import argparse
import dataclasses

import pytest

from rgb2dmp.diagrams.commands import annotate, episodes, generate_demos
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.unveil.annotate import UNVEIL_ANNOTATION
from rgb2dmp.diagrams.unveil.demos import UnveilDemos, slot_episode
from rgb2dmp.diagrams.unveil.scene import VINES, VineSceneConfig
from rgb2dmp.diagrams.unveil.task import UnveilSpec, UnveilTask, scene_record, unveil_scenario
from rgb2dmp.system.errors import InputError


def _parsed(command, argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    return parser.parse_args(argv)


def test_the_vines_are_sparse_by_default_and_the_mockup():
    assert VINES == ("sparse", "mockup")
    assert VineSceneConfig().vine == "sparse" and UnveilSpec(1).vine == "sparse"
    assert load_scenario("unveil").scene_config.vine == "sparse"


def test_episodes_vine_reaches_the_scene_config_the_settings_and_the_records():
    args = _parsed(episodes, ["--policy", "demonstrator-tool", "--seeds", "7000:7002"])
    assert args.vine == "sparse"
    args = _parsed(
        episodes, ["--policy", "demonstrator-tool", "--seeds", "7000:7002", "--vine", "mockup"]
    )
    task = UnveilTask()
    specs = task.specs(range(7000, 7002), args)
    assert [s.vine for s in specs] == ["mockup", "mockup"]
    assert unveil_scenario(specs[0]).scene_config.vine == "mockup"
    assert task.settings(args)["vine"] == "mockup"
    assert scene_record(specs[0]) == {"vine": "mockup", "background_image": None}


def test_generate_demos_vine_reaches_every_slots_scene_and_the_settings():
    args = _parsed(generate_demos, ["--n", "3", "--seed", "1000", "--out", "x", "--vine", "mockup"])
    settings = UnveilDemos().settings(args)
    assert settings["vine"] == "mockup" and settings["background_images"] is None
    for slot, background in enumerate(("white", "foliage", "shapes")):
        spec = slot_episode(1000 + slot, "default", background, slot, settings["vine"])
        assert unveil_scenario(spec).scene_config.vine == "mockup"


def test_annotate_vine_reaches_its_scenes(tmp_path):
    args = _parsed(annotate, ["--seeds", "1000:1002", "--out", str(tmp_path), "--vine", "mockup"])
    UNVEIL_ANNOTATION.check_arguments(args)
    annotation = UNVEIL_ANNOTATION.make_annotation(args, range(1000, 1002), tmp_path, "train")
    assert {spec.vine for spec in annotation._specs.values()} == {"mockup"}


def test_annotate_refuses_the_vine_and_photographs_for_its_own_images(tmp_path):
    for flag, value in (("--vine", "mockup"), ("--background-images", str(tmp_path))):
        args = _parsed(annotate, ["--images", str(tmp_path), "--out", str(tmp_path), flag, value])
        with pytest.raises(InputError, match=f"{flag} is for simulated scenes"):
            UNVEIL_ANNOTATION.check_arguments(args)


def test_an_unknown_vine_is_refused_naming_the_field():
    with pytest.raises(InputError, match="^vine: expected one of"):
        UnveilSpec(1, vine="ivy").validate()
    with pytest.raises(ValueError, match="^vine: expected one of"):
        dataclasses.replace(VineSceneConfig(), vine="ivy").validate()
    with pytest.raises(InputError, match="key scene_config.vine: expected one of"):
        load_scenario("unveil", overrides="scene_config: {vine: ivy}")
    with pytest.raises(SystemExit):
        _parsed(episodes, ["--policy", "p", "--seeds", "1:2", "--vine", "ivy"])
