"""What a task gives the station: its gripper, its scene and the plane the camera looks at.

Each task's lane defines one `StationLayout` (``rgb2dmp.diagrams.<lane>.layout``) and registers
it as its `rgb2dmp.diagrams.tasks.Task.layout`; MakeStation reads the layout of
`Scenario.task` and knows no task by name.

A scene is an object with ``sdf`` (the text of one SDF model with a frame ``base``),
``task_plane_point_W`` and ``task_plane_normal_W`` (m, world; the normal towards the robots),
and optionally ``lights``, the LightParameters of the camera's renderer (without them, the
renderer's default headlight).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

__all__ = ["StationLayout", "scene_plane"]


@dataclass(frozen=True)
class StationLayout:
    """The station's part of one task.

    Attributes:
        gripper: the tool arm's end effector, a key of
            `rgb2dmp.diagrams.station.arm_models.END_EFFECTORS`.
        scene_config_type: the dataclass of the scene's settings, `Scenario.scene_config`
            (built with no arguments for the defaults; it has ``validate()``).
        make_scene: (seed, scene config) -> the scene.
        add_scene: (plant, scene) -> the scene's model instance, parsed into an unfinalized
            plant with ``base`` welded to the world.
        view: (scene config, scene or None) -> (p_WV, n_W): the view centre the camera and the
            tool's home pose are placed from (m, world), and the viewed plane's unit normal
            towards the robots; None stands for a station without a scene.
        tool_rotation: n_W -> R_WT, the tool's orientation at home.
    """

    gripper: str
    scene_config_type: type
    make_scene: Callable[[int, Any], Any]
    add_scene: Callable[[MultibodyPlant, Any], ModelInstanceIndex]
    view: Callable[[Any, Any], tuple[np.ndarray, np.ndarray]]
    tool_rotation: Callable[[np.ndarray], RotationMatrix]


def scene_plane(scene) -> tuple[np.ndarray, np.ndarray]:
    """A scene's task plane: a point and its unit normal towards the robots (m, world; new
    arrays)."""
    return (
        np.array(scene.task_plane_point_W, dtype=float),
        np.array(scene.task_plane_normal_W, dtype=float),
    )
