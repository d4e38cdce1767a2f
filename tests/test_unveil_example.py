"""examples/unveil.py: the shipped policy unveils its default scene, headless; it writes its files
into a new folder and ends with one JSON line."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import cv2
import pytest
from conftest import ROOT

from rgb2dmp.diagrams.episodes.example_files import out_folder
from rgb2dmp.diagrams.unveil.vine_config import VINES
from rgb2dmp.system.errors import InputError

EXAMPLE = ROOT / "examples" / "unveil.py"

# The example script, loaded as a module (examples/ is not a package).
_spec = importlib.util.spec_from_file_location("unveil_example", EXAMPLE)
unveil_example = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(unveil_example)


@pytest.mark.slow
def test_the_example_unveils_its_default_scene_and_its_last_line_is_the_json(tmp_path):
    out = tmp_path / "unveil"
    run = subprocess.run(
        [sys.executable, str(EXAMPLE), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.strip().splitlines()
    summary = json.loads(lines[-1])
    # The outcome: the default seed is one the shipped policy unveils.
    assert summary["seed"] == unveil_example.DEFAULT_SEED
    assert summary["success"] is True and summary["visible_stem_fraction"] >= 0.8
    # The mock-up vine, by default, with its shipped policy.
    assert summary["vine"] == "mockup" and "unveil_mockup_resnet18" in summary["checkpoint"]
    # It says what it does, and how often the policy succeeds, before the result.
    assert any(line.startswith("success: visible stem fraction") for line in lines[:-1])
    assert any("--seeds 140000:140080" in line for line in lines[:-1])
    html = Path(summary["recording_html"])
    assert html.parent == out and html.stat().st_size > 10_000
    assert "<html" in html.read_text(encoding="utf-8")[:2000].lower()
    for key in ("before_png", "after_png"):
        image = cv2.imread(summary[key])
        assert image is not None and image.shape == (480, 640, 3), key


def test_each_vine_runs_its_own_shipped_policy_and_a_missing_checkpoint_is_refused(tmp_path):
    assert set(unveil_example.CHECKPOINTS) == set(VINES)
    for checkpoint in unveil_example.CHECKPOINTS.values():
        assert (checkpoint / "model.safetensors").is_file()
    with pytest.raises(InputError, match="is not a folder"):
        unveil_example.main(["--checkpoint", str(tmp_path / "missing")])


def test_a_folder_with_files_is_refused_and_the_default_is_a_new_numbered_one(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "episode.html").write_text("an earlier run")
    with pytest.raises(InputError, match="not empty"):
        unveil_example.main(["--out", str(tmp_path / "full")])
    assert (tmp_path / "full" / "episode.html").read_text() == "an earlier run"
    with pytest.raises(InputError, match="--seed must be >= 0"):
        unveil_example.main(["--seed", "-1"])
    (tmp_path / "out" / "unveil" / "002").mkdir(parents=True)
    assert out_folder(tmp_path, "unveil", None) == tmp_path / "out" / "unveil" / "003"
