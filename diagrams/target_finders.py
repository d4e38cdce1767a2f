"""Where the grasp's look finds the target in the camera's current image
(`rgb2dmp.diagrams.grasp.RunGrasp`'s ``find_target``).

- `SegmenterTargetFinder`: the segmenter's mask of the target's kind in the RGB image, as the
  shipped policy sees (the robot's own sensing);
- `OracleTargetFinder`: the target's pixels in Drake's label image, for the ground-truth
  policies and the oracle-mask comparison row (never a shipped policy's).
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.diagrams.camera_policy import Rgb
from rgb2dmp.diagrams.grasp import GraspDiagram, TargetFinder
from rgb2dmp.diagrams.station import BodyLabel

__all__ = ["OracleTargetFinder", "SegmenterTargetFinder"]


def SegmenterTargetFinder(grasp: GraspDiagram, segmenter) -> TargetFinder:
    """A finder that runs `segmenter.target_mask(rgb, kind)` (e.g. `rgb2dmp.learned.segmenter.
    Segmenter`) on the camera's current image, with the scene's target kind."""
    port = grasp.diagram.GetOutputPort("camera.rgb_image")
    kind = grasp.station.info.scene.target_kind

    def Find(context) -> np.ndarray | None:
        return segmenter.target_mask(Rgb(port.Eval(context)), kind)

    return Find


def OracleTargetFinder(grasp: GraspDiagram) -> TargetFinder:
    """A finder that reads the target's pixels from the camera's current label image (None
    where none is visible)."""
    info = grasp.station.info
    port = grasp.diagram.GetOutputPort("camera.label_image")
    label = BodyLabel(
        info.plant, info.plant.GetBodyByName(info.scene.target_name, info.scene_instance)
    )

    def Find(context) -> np.ndarray | None:
        mask = np.asarray(port.Eval(context).data[:, :, 0]) == label
        return mask if mask.any() else None

    return Find
