"""What the robot reads of a grasp diagram: its own sensors and model (`RobotView`)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from rgb2dmp.diagrams.episodes.policy_wiring import rgb_array
from rgb2dmp.diagrams.grasp.diagram import GraspDiagram
from rgb2dmp.diagrams.grasp.scene import table_area
from rgb2dmp.diagrams.station.plant import RobotModel

__all__ = ["RobotView"]


class RobotView:
    """What the robot's policy, look and controller read of a grasp diagram's root context:
    its own sensors and model, never the plant, a free body's pose or a label image (the ground
    truth is `rgb2dmp.diagrams.grasp.judge.GraspJudge`'s).

    Attributes:
        robot: the robot's own model (`RobotModel`: the arms' bases, the gripper, the camera's
            calibration).
        camera_info: the camera's intrinsics.
        target_kind: the kind of object the task asks for.
        table_top_z: the table top's height (m, world).
        table_area: ((x_min, x_max), (y_min, y_max)) of the table top objects stand on (m).
    """

    def __init__(self, grasp: GraspDiagram):
        info = grasp.station.info
        self._port = {name: grasp.diagram.GetOutputPort(name) for name in _ROBOT_PORTS}
        self.robot = RobotModel.from_scenario(info.scenario)
        self.camera_info = info.camera_info
        self.target_kind = str(info.scene.target_kind)
        self.table_top_z = float(info.scene.table_top_z)
        self.table_area = table_area(info.scene)

    def Rgb(self, context) -> np.ndarray:
        """The camera's current colour image, uint8 (H, W, 3)."""
        return rgb_array(self._port["camera.rgb_image"].Eval(context))

    def X_WC(self, context) -> RigidTransform:
        """The camera's pose (the camera arm's kinematics and the camera's calibration)."""
        return self._port["camera.X_WC"].Eval(context)

    def X_WT(self, context) -> RigidTransform:
        """The tool frame's pose (the tool arm's kinematics)."""
        return self._port["tool_arm.X_WT"].Eval(context)

    def FingerWidth(self, context) -> float:
        """The measured finger opening (m)."""
        return float(self._port["tool_gripper.width_measured"].Eval(context)[0])

    def JointPositions(self, context) -> dict[str, np.ndarray]:
        """The measured joint positions of "camera_arm" and "tool_arm" (rad, shape (6,)) and of
        "tool_gripper" (each finger's, m, shape (2,))."""
        return {
            "camera_arm": np.array(self._port["camera_arm.position_measured"].Eval(context)),
            "tool_arm": np.array(self._port["tool_arm.position_measured"].Eval(context)),
            "tool_gripper": np.array(self._port["tool_gripper.state_estimated"].Eval(context))[:2],
        }


_ROBOT_PORTS = (
    "camera.rgb_image",
    "camera.X_WC",
    "tool_arm.X_WT",
    "tool_gripper.width_measured",
    "camera_arm.position_measured",
    "tool_arm.position_measured",
    "tool_gripper.state_estimated",
)
"""The grasp diagram's output ports a RobotView reads."""
