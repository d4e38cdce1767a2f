"""Where the grasp's look finds the target, and which pixels are taken, in the camera's current
image (`rgb2dmp.diagrams.grasp.attempts.RunGrasp`'s ``find_target``, returning a `LookImage`).

- `SegmenterTargetFinder`: the segmenter's mask of the target's kind in the RGB image, as the
  shipped policy sees (the robot's own sensing, through a `RobotView`), outside the robot's own
  body: the look's images show the lifted arm and hand, which a segmenter trained with the arm
  at home takes for objects (its links for a box; the shipped one is trained on the look's
  images too, `rgb2dmp generate-segmentation --scenes look`). The robot's pixels are its own
  model rendered alone at its measured joints (`RobotSilhouette`, a self-filter: nothing of the
  scene is read); taken: any object class, and the robot;
- `OracleTargetFinder`: the target's pixels in Drake's label image, for the ground-truth
  policies and the oracle-mask comparison row (never a shipped policy's); taken: the pixels
  of the scene's objects and of the robot.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams, RenderLabel
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from rgb2dmp.diagrams.grasp.diagram import GraspDiagram
from rgb2dmp.diagrams.grasp.look import LookImage, TargetFinder
from rgb2dmp.diagrams.grasp.robot_view import RobotView
from rgb2dmp.diagrams.station.camera import BodyLabel, CameraMountPose
from rgb2dmp.diagrams.station.plant import AddRobotModels, RobotModel

__all__ = ["OracleTargetFinder", "RobotLabels", "RobotSilhouette", "SegmenterTargetFinder"]


class RobotSilhouette:
    """The robot's own pixels in its camera's image, from its own model: both arms, the camera
    mount and the gripper, without any scene, at given joint positions, rendered as a label
    image by the camera on the camera mount (its calibrated pose and intrinsics). Where an
    object stands in front of the robot the pixel is the robot's too (what it hides is not
    known).

    The model and its renderer are built on the first call (with its render 0.17-0.21 s); each
    render after it takes about 9 ms, where the label image of the whole scene took 33 ms
    (640 x 480, median of 40, a 2-core AMD EPYC).
    """

    def __init__(self, robot: RobotModel):
        self._robot = robot

    @cached_property
    def _scene(self):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        names = ("camera_arm", "camera_mount", "tool_arm", "tool_gripper")
        instances = dict(zip(names, AddRobotModels(plant, self._robot), strict=True))
        plant.Finalize()
        scene_graph.AddRenderer(
            self._robot.camera.renderer_name, MakeRenderEngineVtk(RenderEngineVtkParams())
        )
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        body, X_BC = CameraMountPose(plant, self._robot.camera)
        camera = self._robot.camera.MakeCameras()[0]
        view = (camera, plant.GetBodyFrameIdOrThrow(body.index()), X_BC)
        return plant, scene_graph, instances, context, view

    def Mask(self, joint_positions: dict[str, np.ndarray]) -> np.ndarray:
        """The robot's pixels, bool (H, W), with the joints at `joint_positions`
        (`RobotView.JointPositions`: "camera_arm", "tool_arm" in rad, "tool_gripper" in m)."""
        plant, scene_graph, instances, context, view = self._scene
        plant_context = plant.GetMyMutableContextFromRoot(context)
        for name, q in joint_positions.items():
            plant.SetPositions(plant_context, instances[name], q)
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
        labels = np.asarray(query.RenderLabelImage(*view).data[:, :, 0])
        return labels <= int(RenderLabel.kMaxUnreserved)


def RobotLabels(grasp: GraspDiagram) -> np.ndarray:
    """The label values of the robot's own bodies (both arms, the camera mount, the gripper) in
    the station's label image."""
    info = grasp.station.info
    instances = (info.camera_arm, info.camera_mount, info.tool_arm, info.tool_gripper)
    return np.array(
        [
            BodyLabel(info.plant, info.plant.get_body(index))
            for instance in instances
            for index in info.plant.GetBodyIndices(instance)
        ]
    )


def SegmenterTargetFinder(view: RobotView, segmenter) -> TargetFinder:
    """A finder that runs `segmenter.look(rgb, kind, ignore)` (e.g.
    `rgb2dmp.learned.segmenter.Segmenter`) on the camera's current image, with the task's
    target kind, ignoring the robot's own pixels (`RobotSilhouette` at the measured joints); it
    reads only `view`."""
    silhouette = RobotSilhouette(view.robot)

    def Find(context) -> LookImage:
        own = silhouette.Mask(view.JointPositions(context))
        return LookImage(*segmenter.look(view.Rgb(context), view.target_kind, ignore=own))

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
