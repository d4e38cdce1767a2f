"""Fixtures shared by the tests.

Tiers: `make test` runs the tests not marked ``slow`` (unit and small integration tests);
`make test-all` runs every test, the closed-loop success-rate regressions included.
"""

from __future__ import annotations

from pathlib import Path

import pytest

# torch before any VTK render (DEVELOPERS.md, Pitfalls): test_projection and test_scenes render
# without the station, whose camera module imports it otherwise.
import rgb2dmp.learned  # noqa: F401
from rgb2dmp.system.sample_sets import default_real_data_root

ROOT = Path(__file__).resolve().parents[1]
"""The repository's root."""

CHECKPOINTS = ROOT / "learned" / "checkpoints"
"""The shipped checkpoints."""


@pytest.fixture(scope="module")
def real_data() -> Path:
    """The authors' real demo set ($RGB2DMP_REAL_DATA, else ../shared/datasets/unveil_real);
    the test is skipped, with that reason, where it is absent."""
    root = default_real_data_root()
    if not (root / "train").is_dir() or not (root / "dev").is_dir():
        pytest.skip(f"real demo set not found at {root}; set RGB2DMP_REAL_DATA")
    return root
