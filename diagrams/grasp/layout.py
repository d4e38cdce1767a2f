"""The grasp task's station: the table top seen from above, the RG2-like gripper horizontal."""

from __future__ import annotations

import numpy as np
from pydrake.math import RotationMatrix

from rgb2dmp.diagrams.grasp.scene import AddClutterScene, ClutterSceneConfig, make_clutter_scene
from rgb2dmp.diagrams.station.layout import StationLayout, scene_plane
from rgb2dmp.system.grasp_geometry import planar_tool_rotation

__all__ = ["GRASP_LAYOUT"]


def _table_view(config: ClutterSceneConfig, scene) -> tuple[np.ndarray, np.ndarray]:
    """The table top's centre seen from above (m, world; normal +z): the scene's task plane, or
    without a scene where `config`'s table top would be."""
    if scene is None:
        return np.array([config.table_centre_x, 0.0, config.table_top_z]), np.array([0.0, 0.0, 1.0])
    return scene_plane(scene)


def _planar_grasp_home(n_W) -> RotationMatrix:
    """The planar grasp's home orientation: approach axis horizontal along world +x, fingers
    closing along world y (`rgb2dmp.system.grasp_geometry.planar_tool_rotation` at yaw 0)."""
    return RotationMatrix(planar_tool_rotation(0.0))


GRASP_LAYOUT = StationLayout(
    gripper="rg2_gripper",
    scene_config_type=ClutterSceneConfig,
    make_scene=make_clutter_scene,
    add_scene=AddClutterScene,
    view=_table_view,
    tool_rotation=_planar_grasp_home,
)
"""The clutter table, the RG2-like gripper at home with its approach axis along world +x."""
