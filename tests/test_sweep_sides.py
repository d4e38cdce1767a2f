"""benchmarks/sweep_sides.py: the side rules on the ground truth learn a side that is learnable."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "sweep_sides.py"


@pytest.fixture(scope="module")
def sweep_sides():
    spec = importlib.util.spec_from_file_location("sweep_sides", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
