"""The bad-input probe's fixtures for the unveil scene options and show-scenes
(benchmarks/probe_cases.py): each builds the input its case claims to feed."""

import os

import pytest
from conftest import ROOT

from rgb2dmp.diagrams.unveil.backgrounds import photo_files
from rgb2dmp.diagrams.unveil.scene_sheet import real_images
from rgb2dmp.system.errors import InputError


@pytest.fixture
def probe(monkeypatch):
    """The probe's modules, importable as the runner imports them (from benchmarks/)."""
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    import bad_inputs
    import probe_cases
    import probe_harness

    return bad_inputs, probe_cases, probe_harness


def test_no_usable_photo_folder_is_refused_for_its_three_visible_files(probe, tmp_path):
    _, cases, harness = probe
    fx = harness.Fixtures(tmp_path, None)
    with pytest.raises(InputError, match="no usable photograph among its 3 file"):
        photo_files(cases.photo_folder(fx, cases.NO_USABLE_PHOTO))
    usable, skipped = photo_files(cases.photo_folder(fx, {"a.png": 128}))
    assert [p.name for p in usable] == ["a.png"] and skipped == []
    missing = cases.photo_folder(fx, None)
    assert not missing.exists()


def test_texture_cache_is_a_new_folder_for_the_block_and_the_variable_is_restored(
    probe, tmp_path, monkeypatch
):
    _, cases, harness = probe
    fx = harness.Fixtures(tmp_path, None)
    monkeypatch.setenv("RGB2DMP_CACHE", "before")
    with cases.texture_cache(fx) as cache:
        assert os.environ["RGB2DMP_CACHE"] == str(cache) and not cache.exists()
    assert os.environ["RGB2DMP_CACHE"] == "before"
    monkeypatch.delenv("RGB2DMP_CACHE")
    with cases.texture_cache(fx):
        pass
    assert "RGB2DMP_CACHE" not in os.environ


def test_fake_real_set_holds_two_readable_samples(probe, tmp_path):
    _, cases, harness = probe
    root = cases.fake_real_set(harness.Fixtures(tmp_path, None))
    assert [name for name, _ in real_images(root, "train", 2)] == ["s0", "s1"]
    with pytest.raises(InputError, match="--count 3"):
        real_images(root, "train", 3)


def test_probe_case_names_are_unique(probe):
    bad_inputs, _, _ = probe
    names = [name for _, name, _, _ in bad_inputs.CASES]
    assert len(names) == len(set(names))
