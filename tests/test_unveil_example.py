"""examples/unveil.py runs headless, writes its files and ends with one JSON line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]


def test_example_runs_and_its_last_line_is_the_json(tmp_path):
    out = tmp_path / "unveil"
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "unveil.py"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.strip().splitlines()
    summary = json.loads(lines[-1])
    assert isinstance(summary["success"], bool)
    assert 0.0 <= summary["visible_stem_fraction"] <= 1.0
    assert summary["success"] == (summary["visible_stem_fraction"] >= 0.8)
    assert "unveil_sim_resnet18" in summary["policy"]
    # It says what it does before the result.
    assert any("visible stem fraction" in line for line in lines[:-1])
    html = Path(summary["recording_html"])
    assert html.parent == out and html.stat().st_size > 10_000
    assert "<html" in html.read_text(encoding="utf-8")[:2000].lower()
    for key in ("before_png", "after_png"):
        image = cv2.imread(summary[key])
        assert image is not None and image.shape == (480, 640, 3), key
