"""examples/grasp_clutter.py: the shipped grasp policy grasps its default scene's target,
headless; it writes its files into a new folder and ends with one JSON line."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import cv2
import pytest
from conftest import ROOT

from rgb2dmp.system.errors import InputError

EXAMPLE = ROOT / "examples" / "grasp_clutter.py"

# The example script, loaded as a module (examples/ is not a package).
_spec = importlib.util.spec_from_file_location("grasp_example", EXAMPLE)
grasp_example = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(grasp_example)


@pytest.mark.slow
def test_the_example_grasps_its_default_target_and_its_last_line_is_the_json(tmp_path):
    out = tmp_path / "grasp"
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
    assert summary["seed"] == grasp_example.DEFAULT_SEEDS["dense"] and summary["clutter"] == "dense"
    assert summary["success"] is True and summary["success_attempt"] == 1
    assert summary["target_height_m"] >= 0.05
    assert "grasp_dense_resnet18" in summary["checkpoint"]
    assert any(line.startswith("success at attempt 1") for line in lines[:-1])
    html = Path(summary["recording_html"])
    assert html.parent == out and html.stat().st_size > 10_000
    for key in ("before_png", "after_png"):
        image = cv2.imread(summary[key])
        assert image is not None and image.shape == (480, 640, 3), key


def test_bad_input_is_refused_before_anything_runs(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "episode.html").write_text("an earlier run")
    with pytest.raises(InputError, match="not empty"):
        grasp_example.main(["--out", str(tmp_path / "full")])
    with pytest.raises(InputError, match="mug"):
        grasp_example.main(["--target", "cup", "--out", str(tmp_path / "a")])
    with pytest.raises(InputError, match="not a folder"):
        grasp_example.main(["--checkpoint", str(tmp_path / "none"), "--out", str(tmp_path / "b")])
    with pytest.raises(InputError, match="--seed"):
        grasp_example.main(["--seed", "-1"])
    with pytest.raises(InputError, match="clutter"):
        grasp_example.main(["--clutter", "foam", "--out", str(tmp_path / "c")])
    with pytest.raises(InputError, match="shapes"):
        grasp_example.main(
            ["--clutter", "sparse", "--shapes", "unseen", "--out", str(tmp_path / "d")]
        )
    assert not any((tmp_path / name).exists() for name in "abcd")
