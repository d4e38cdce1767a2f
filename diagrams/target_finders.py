"""Where the grasp's look finds the target, and which pixels are taken, in the camera's current
image (`rgb2dmp.diagrams.grasp.RunGrasp`'s ``find_target``, returning a `LookImage`).

- `SegmenterTargetFinder`: the segmenter's mask of the target's kind in the RGB image, as the
  shipped policy sees (the robot's own sensing), outside the robot's own body: the look's
  images show the lifted arm and hand, which a segmenter trained with the arm at home takes
  for objects (its links for a box; the shipped one is trained on the look's images too,
  `rgb2dmp generate-segmentation --scenes look`). The robot's pixels are those of its bodies
  in the label image, what a robot gets by rendering its own model at its measured joints (a
  self-filter; nothing about the scene's objects is read there); taken: any object class, and
  the robot;
- `OracleTargetFinder`: the target's pixels in Drake's label image, for the ground-truth
  policies and the oracle-mask comparison row (never a shipped policy's); taken: the pixels
  of the scene's objects and of the robot.
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.diagrams.camera_policy import Rgb
from rgb2dmp.diagrams.grasp import GraspDiagram, LookImage, TargetFinder
from rgb2dmp.diagrams.station import BodyLabel

__all__ = ["OracleTargetFinder", "RobotLabels", "SegmenterTargetFinder"]


def RobotLabels(grasp: GraspDiagram) -> np.ndarray:
    """The label values of the robot's own bodies (both arms, the camera mount, the gripper)."""
    info = grasp.station.info
    instances = (info.camera_arm, info.camera_mount, info.tool_arm, info.tool_gripper)
    return np.array(
        [
            BodyLabel(info.plant, info.plant.get_body(index))
            for instance in instances
            for index in info.plant.GetBodyIndices(instance)
        ]
    )


def SegmenterTargetFinder(grasp: GraspDiagram, segmenter) -> TargetFinder:
    """A finder that runs `segmenter.look(rgb, kind, ignore)` (e.g.
    `rgb2dmp.learned.segmenter.Segmenter`) on the camera's current image, with the scene's
    target kind, ignoring the robot's own pixels (`RobotLabels`)."""
    rgb_port = grasp.diagram.GetOutputPort("camera.rgb_image")
    label_port = grasp.diagram.GetOutputPort("camera.label_image")
    kind = grasp.station.info.scene.target_kind
    robot = RobotLabels(grasp)

    def Find(context) -> LookImage:
        own = np.isin(np.asarray(label_port.Eval(context).data[:, :, 0]), robot)
        return LookImage(*segmenter.look(Rgb(rgb_port.Eval(context)), kind, ignore=own))

    return Find


def OracleTargetFinder(grasp: GraspDiagram) -> TargetFinder:
    """A finder that reads the target's pixels (None where none is visible) and those of every
    object and of the robot from the camera's current label image."""
    info = grasp.station.info
    port = grasp.diagram.GetOutputPort("camera.label_image")
    objects = [
        BodyLabel(info.plant, info.plant.GetBodyByName(item.name, info.scene_instance))
        for item in info.scene.objects
    ]
    label = objects[[item.name for item in info.scene.objects].index(info.scene.target_name)]
    taken = np.concatenate([objects, RobotLabels(grasp)])

    def Find(context) -> LookImage:
        image = np.asarray(port.Eval(context).data[:, :, 0])
        mask = image == label
        return LookImage(mask if mask.any() else None, np.isin(image, taken))

    return Find
