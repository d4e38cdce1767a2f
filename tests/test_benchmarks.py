"""benchmarks/ scripts whose logic is more than printing: their input checks and analyses
(the episodes they run are exercised by their use, learned/checkpoints/README.md)."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def mirror_failures():
    return _load("mirror_failures")


@pytest.fixture(scope="module")
def sweep_sides():
    return _load("sweep_sides")


def test_a_file_that_is_not_an_episodes_record_is_named(mirror_failures, tmp_path):
    bad = tmp_path / "episodes.json"
    bad.write_text("{not json")
    with pytest.raises(SystemExit, match="is not an episodes.json"):
        mirror_failures.main([str(bad)])
    bad.write_text(json.dumps({"episodes": []}))
    with pytest.raises(SystemExit, match="viewpoint"):
        mirror_failures.main([str(bad)])


def test_runs_with_other_path_options_are_refused(mirror_failures, tmp_path):
    records = tmp_path / "episodes.json"
    run = {"policy": "p", "episodes": [], "viewpoint": "random", "background": "white"}
    records.write_text(json.dumps({**run, "path_scale": [1.2, 1.0]}))
    with pytest.raises(SystemExit, match="path-scale"):
        mirror_failures.main([str(records)])


def test_no_failed_episode_runs_nothing(mirror_failures, tmp_path, capsys):
    records = tmp_path / "episodes.json"
    episode = {"seed": 1, "success": True, "visible_stem_fraction": 1.0, "weights": [[0] * 10] * 2}
    run = {"policy": "p", "episodes": [episode], "viewpoint": "random", "background": "white"}
    records.write_text(json.dumps(run))
    assert mirror_failures.main([str(records), "--json"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "0 of 1 episodes failed" in out[0]
    assert json.loads(out[-1]) == {"records": str(records), "failed": 0, "fixed": 0, "rows": []}


def test_a_side_decided_by_the_hinge_is_found_and_the_camera_alone_misses_it(sweep_sides):
    rng = np.random.default_rng(0)
    records, features = [], []
    for _ in range(200):
        f = dict(zip(sweep_sides.GROUND_TRUTH_FEATURES, rng.normal(size=5), strict=True))
        right = f["hinge_offset"] > 0  # only the side of the hinge unveils
        records.append({"tool_side": 1, "tool": float(right), "other": float(not right)})
        features.append(f)
    rules = sweep_sides.SideRules(records, features, threshold=0.8)
    assert rules["camera_angle+hinge_offset"] >= 195
    assert rules["camera_angle"] < 150
