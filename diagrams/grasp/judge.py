"""The judge of a grasp episode: the target's ground truth, read from the simulated plant (its
free body's pose, the plant's contact results) and the label image.

Only the judge reads these. The policy, the look and the controller read the robot's own
sensors and model (`rgb2dmp.diagrams.grasp.robot_view.RobotView`); `tests/test_policy_fence.py`
runs the shipped policies with every other reader poisoned.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from rgb2dmp.diagrams.station.camera import BodyLabel
from rgb2dmp.diagrams.station.station import StationInfo

__all__ = ["DROPPED", "GraspJudge", "TOPPLED_IN_HAND", "UPRIGHT_DEG"]

UPRIGHT_DEG = 30.0
"""A held target with an up axis (every kind but the ball) stands within this of vertical (deg)."""

DROPPED = "target dropped"
"""The failure of a target the fingers let go of, or that sank under the success height."""

TOPPLED_IN_HAND = "target toppled between the fingers"
"""The failure of a target held high enough but tilted over UPRIGHT_DEG."""


class GraspJudge:
    """The ground truth of a grasp episode's target in a root context of a diagram around the
    station of `info` (its StationInfo): its pose, its height above the table, the contacts of
    the fingers with it, its pixels in a label image."""

    def __init__(self, info: StationInfo):
        self._plant = info.plant
        self._body = info.plant.GetBodyByName(info.scene.target_name, info.scene_instance)
        self._label = BodyLabel(info.plant, self._body)
        self._target = info.scene.target
        self._tool_frame = info.tool_frame
        self._top = info.scene.table_top_z
        self._table = (info.scene.table_centre_W[:2], np.array(info.scene.table_size_xy) / 2)
        self._inspector = info.scene_graph.model_inspector()
        self._fingers = {
            info.plant.GetBodyByName(name, info.tool_gripper).index()
            for name in ("left_finger", "right_finger")
        }

    def mask(self, label_image) -> np.ndarray:
        """The target's pixels in a label image (ImageLabel16I), bool, shape (H, W)."""
        return np.asarray(label_image.data[:, :, 0]) == self._label

    def Pose(self, context) -> RigidTransform:
        """X_WO: the target's pose in world."""
        plant_context = self._plant.GetMyContextFromRoot(context)
        return self._plant.EvalBodyPoseInWorld(plant_context, self._body)

    def InTool(self, context) -> np.ndarray:
        """p_TO: the target's centre (half its height up its axis) in the tool frame (m)."""
        plant_context = self._plant.GetMyContextFromRoot(context)
        X_WO = self.Pose(context)
        p_WO = X_WO @ np.array([0.0, 0.0, self._target.height / 2])
        return self._tool_frame.CalcPoseInWorld(plant_context).inverse() @ p_WO

    def Height(self, context) -> float:
        """The target's lowest point above the table top (m): a ball's exactly, another's
        approximated by its bounding footprint circle about its tilted axis."""
        X_WO = self.Pose(context)
        if self._target.kind == "ball":  # rolls: its lowest point is its centre less its radius
            centre = X_WO @ np.array([0.0, 0.0, self._target.height / 2])
            return float(centre[2] - self._target.height / 2 - self._top)
        axis = X_WO.rotation().col(2)
        spread = self._target.footprint_radius * np.sqrt(max(0.0, 1.0 - axis[2] ** 2))
        lowest = min(X_WO.translation()[2], (X_WO @ [0, 0, self._target.height])[2]) - spread
        return float(lowest - self._top)

    def Squeezed(self, context) -> bool:
        """Both fingers touch the target: a hydroelastic or point contact of each finger body
        with it in the plant's contact results."""
        plant_context = self._plant.GetMyContextFromRoot(context)
        results = self._plant.get_contact_results_output_port().Eval(plant_context)
        pairs = [
            (c.bodyA_index(), c.bodyB_index())
            for c in (
                results.point_pair_contact_info(i) for i in range(results.num_point_pair_contacts())
            )
        ]
        for i in range(results.num_hydroelastic_contacts()):
            surface = results.hydroelastic_contact_info(i).contact_surface()
            pairs.append((self._BodyOf(surface.id_M()), self._BodyOf(surface.id_N())))
        target = self._body.index()
        touching = {b for a, b in pairs if a == target} | {a for a, b in pairs if b == target}
        return self._fingers <= touching

    def _BodyOf(self, geometry_id):
        return self._plant.GetBodyFromFrameId(self._inspector.GetFrameId(geometry_id)).index()

    def Held(self, context, success_height: float) -> bool:
        """Squeezed between the fingers (`Squeezed`) and at least `success_height` above the
        table."""
        return bool(self.Squeezed(context) and self.Height(context) >= success_height)

    def Tilt(self, context) -> float:
        """The angle between the target's up axis (its body z) and world z (deg)."""
        cos = float(np.clip(self.Pose(context).rotation().col(2)[2], -1.0, 1.0))
        return float(np.degrees(np.arccos(cos)))

    def HoldFault(self, context, success_height: float) -> str | None:
        """Why the target is not held at this instant, or None: DROPPED (not squeezed by
        both fingers, or its lowest point under `success_height` above the table), or
        TOPPLED_IN_HAND (held, but a kind with an up axis tilted over UPRIGHT_DEG)."""
        if not self.Held(context, success_height):
            return DROPPED
        if self._target.kind != "ball" and self.Tilt(context) > UPRIGHT_DEG:
            return TOPPLED_IN_HAND
        return None

    def Failure(self, context) -> str | None:
        """ "target toppled" (axis over 45 degrees from vertical; not for a ball), "target left
        the table", or None."""
        X_WO = self.Pose(context)
        centre, half = self._table
        if X_WO.translation()[2] < self._top - 0.02 or np.any(
            np.abs(X_WO.translation()[:2] - centre) > half
        ):
            return "target left the table"
        upright = X_WO.rotation().col(2)[2] >= np.cos(np.deg2rad(45.0))
        if self._target.kind != "ball" and not upright:  # a ball rolls, it does not topple
            return "target toppled"
        return None
