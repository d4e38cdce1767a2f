"""Where the camera arm holds the camera in an episode: the default view or a seeded random one.

"default" is the demos' viewpoint (DEFAULT_DISTANCE, image plane parallel to the task plane);
"random" draws, per scene seed (`RandomViewpoint`), the distance uniformly in DISTANCE_RANGE and
the yaw and pitch tilts uniformly in +-MAX_TILT_DEG; a draw the camera arm cannot reach is
redrawn from the same stream (`BuildAtViewpoint`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict
from typing import TypeVar

import numpy as np

from rgb2dmp.diagrams.station.scenario import ViewpointConfig
from rgb2dmp.system.errors import InputError

__all__ = [
    "DEFAULT_DISTANCE",
    "DISTANCE_RANGE",
    "MAX_TILT_DEG",
    "VIEWPOINTS",
    "BuildAtViewpoint",
    "RandomViewpoint",
]

T = TypeVar("T")

VIEWPOINTS = ("default", "random")

MAX_TILT_DEG = 10.0
"""Largest yaw and pitch tilt of a random viewpoint (degrees).

Why 10: beyond it, a camera turned towards the tool arm's side (yaw > 0, pitch < 0) sees the
tool arm's links pass in front of the lens while the gripper holds the leaves (at yaw +13,
pitch -14 deg the arm covers the whole image at the end, whatever the policy): the success
would measure the station's layout, not the policy."""

DEFAULT_DISTANCE = 0.68
"""The demos' camera distance (m)."""

DISTANCE_RANGE = (0.5, 1.0)
"""Random viewpoint distances (m), the camera arm's range."""

_VIEWPOINT_STREAM = 0x56494557  # "VIEW": the viewpoint's random stream, apart from the scene's.
_MAX_VIEWPOINT_DRAWS = 8


def RandomViewpoint(seed: int, draw: int = 0) -> ViewpointConfig:
    """The `draw`-th random viewpoint of scene `seed` (same seed and draw, same viewpoint).

    Returns:
        distance in DISTANCE_RANGE (m, rounded to 0.1 mm), yaw and pitch in [-MAX_TILT_DEG,
        MAX_TILT_DEG] degrees (rounded to 0.001).
    """
    rng = np.random.default_rng([_VIEWPOINT_STREAM, int(seed)])
    values = rng.uniform(
        [DISTANCE_RANGE[0], -MAX_TILT_DEG, -MAX_TILT_DEG],
        [DISTANCE_RANGE[1], MAX_TILT_DEG, MAX_TILT_DEG],
        size=(int(draw) + 1, 3),
    )[-1]
    return ViewpointConfig(
        distance=round(float(values[0]), 4),
        yaw_deg=round(float(values[1]), 3),
        pitch_deg=round(float(values[2]), 3),
    )


def BuildAtViewpoint(
    seed: int, viewpoint: str, build: Callable[[ViewpointConfig], T]
) -> tuple[T, dict]:
    """``build(viewpoint)`` for a scene's viewpoint, redrawing unreachable random viewpoints.

    With ``viewpoint == "random"``, a draw the camera arm cannot reach (`build` raises
    `station.UnreachableViewpointError`) is replaced by the seed's next draw, up to
    _MAX_VIEWPOINT_DRAWS draws; the default viewpoint is built as it is.

    Args:
        seed: the scene seed (it seeds the random draws).
        viewpoint: one of VIEWPOINTS.
        build: builds from a ViewpointConfig (a diagram, or a whole demonstration).

    Returns:
        (build's value, the viewpoint used: {"distance", "yaw_deg", "pitch_deg", "draws"}).

    Raises:
        InputError: an unknown `viewpoint`.
        ValueError: from `build`; the last draw's UnreachableViewpointError when none is
            reachable.
    """
    from rgb2dmp.diagrams.station.station import UnreachableViewpointError

    if viewpoint not in VIEWPOINTS:
        raise InputError(f"viewpoint must be one of {VIEWPOINTS}; got {viewpoint!r}")
    if viewpoint == "default":
        config = ViewpointConfig(distance=DEFAULT_DISTANCE)
        return build(config), {**asdict(config), "draws": 1}
    for draw in range(_MAX_VIEWPOINT_DRAWS):
        config = RandomViewpoint(seed, draw)
        try:
            return build(config), {**asdict(config), "draws": draw + 1}
        except UnreachableViewpointError:
            if draw + 1 == _MAX_VIEWPOINT_DRAWS:
                raise
