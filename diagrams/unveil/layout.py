"""The unveil task's station: the vine scene (sparse or mock-up) seen along +x, the unveiling
gripper facing it."""

from __future__ import annotations

import numpy as np

from rgb2dmp.diagrams.station.layout import StationLayout
from rgb2dmp.diagrams.station.viewpoint import DEFAULT_N_W, DEFAULT_P_WV, plane_rotation
from rgb2dmp.diagrams.unveil.scene import AddVineScene, VineSceneConfig
from rgb2dmp.diagrams.unveil.vines import make_unveil_scene

__all__ = ["UNVEIL_LAYOUT"]


def _vine_view(config: VineSceneConfig, scene) -> tuple[np.ndarray, np.ndarray]:
    """The vine plane's view centre (0, 0, 1.0) m, seen along +x, with or without a scene."""
    return DEFAULT_P_WV.copy(), DEFAULT_N_W.copy()


UNVEIL_LAYOUT = StationLayout(
    gripper="unveil_gripper",
    scene_config_type=VineSceneConfig,
    make_scene=make_unveil_scene,
    add_scene=AddVineScene,
    view=_vine_view,
    tool_rotation=plane_rotation,
)
"""The vine, the unveiling gripper at home facing into the vine plane (plane_rotation)."""
