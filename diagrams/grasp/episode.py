"""The closed-loop grasp diagram: camera image -> policy -> 3-DoF DMP -> table -> tool arm.

    station "camera.rgb_image" --> ZeroOrderHold (sampled at capture_time; RunGrasp writes a
        new image into it before a second attempt) --> policy
    policy "weights" (3 K: x / width, y / height, image yaw / 2 pi)
        --> DmpTrajectorySource "dmp" (forward) and "dmp.reverse" (s from 1 to 0)
        --> NormalizedToImage --> ImageToPlaneProjection (x, y onto the table top)
                              --> ImageYawToWorld (the yaw through the camera pose)
        --> GraspMotion "p_W_path", "yaw_path" (and "p_W_reverse", "yaw_reverse")
    policy "weights" --> PathEndpoints "start" --> the same --> GraspMotion "p_W_start", ...
    GraspMotion "X_WT" --> station "tool_arm.desired_pose" (differential IK)
    GraspMotion "width_commanded" --> ZeroOrderHold (the differential IK's period)
        --> station "tool_gripper.width_commanded"
    GraspMotion "follow_start_time", "reverse_start_time" --> the two DMP sources

One attempt (GraspOptions, times from the attempt's capture t0, s): the tool waits at home
(out of the camera's view) while the image is taken; it moves above the path's start and comes
down to the grasp height there (`approach_position`, the unveil approach), follows the DMP
(pushing the clutter aside) with its approach axis horizontal along the DMP's yaw, its fingers
nearly closed on the way in and open before they reach the target (`widen_distances`), closes its
fingers (the command ramps to 0; each finger's PD saturates at 40 N) and settles. Then the robot
judges its grasp from its finger opening (`tool_gripper.width_measured`): fingers that closed
past `empty_width` hold nothing. Holding something: lift `lift_height` and hold. Empty: open,
run the DMP reversed back to the path's start, go back home, take a new image and try again
(`max_attempts`). The ground truth (never read by the policy or the judgement) decides the
success: the target between the fingers (touched by both: Drake's contact results) and at least
`success_height` above the table at the start and at the end of the hold.

The look (when another attempt is left and RunGrasp has a target finder): fingers that hold
something may hold a neighbour, so after the hold the robot takes an image, carries the lifted
hand back along its approach axis (`look_shift`), takes another and asks whether the target's
mask followed the hand's image shift, or stayed on the table where the pads closed
(`rgb2dmp.system.grasp_look.look_verdict`; anything else leaves the judgement to the opening).
Seen left behind, the hand holds something else: it sets it aside (rises `aside_height`,
carries it to a free spot of the table seen in the look's second image, `set_aside_spot`, puts
it down and opens), goes home, and the next attempt's image shows the target without it.

Exported output ports: the station's ``camera.rgb_image``, ``camera.label_image``,
``camera.X_WC``, ``tool_arm.X_WT``, ``tool_gripper.width_measured``,
``tool_gripper.state_estimated``, ``camera_arm.position_measured``,
``tool_arm.position_measured``; ``camera.rgb_image_captured``, ``camera.X_WC_captured`` (the
latched ones) and ``policy.weights``.

What the robot reads and what judges it are apart: the policy, the look and the motion read a
`RobotView` (the camera's images and calibrated pose, the arms' measured joints and
kinematics, the finger opening, the robot's own model); only the judge
(`rgb2dmp.diagrams.grasp.judge.GraspJudge`) reads the target's pose, the contacts and the label
image.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold
from pydrake.systems.sensors import ImageGrey8U, ImageLabel16I

from rgb2dmp.diagrams.episodes.policy_wiring import (
    AddCameraLatches,
    AddLatch,
    AddPolicy,
    CheckedOptions,
    CheckSceneScenario,
    ExportStationOutputs,
    PolicyKernels,
    ProjectPixelPath,
    Rgb,
    StartEpisode,
    WriteEpisodeRecording,
)
from rgb2dmp.diagrams.grasp.judge import GraspJudge
from rgb2dmp.diagrams.grasp.policies import PAD_SETBACK
from rgb2dmp.diagrams.grasp.scene import TableArea
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.station.station import (
    GRIPPER_OPEN_WIDTH,
    BodyLabel,
    InitializeStationContext,
    MakeStation,
    RobotModel,
    Station,
)
from rgb2dmp.diagrams.unveil.episode import EpisodeTiming
from rgb2dmp.system.constant_sources import ConstantValue
from rgb2dmp.system.dmp import kernel_matrix
from rgb2dmp.system.dmp_source import DmpTrajectorySource
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.grasp_geometry import image_yaw_to_world, planar_tool_rotation
from rgb2dmp.system.grasp_look import (
    hand_followed,
    look_verdict,
    mask_centroid,
    set_aside_spot,
)
from rgb2dmp.system.pinhole import (
    intrinsics_from_camera_info,
    project_pixel_to_plane_with_camera_info,
    project_world_to_pixel,
)
from rgb2dmp.system.projection import ImageToPlaneProjection
from rgb2dmp.system.tool_motion import PathEndpoints, approach_position, quintic_blend

__all__ = [
    "N_DOFS",
    "RETRACTS",
    "GraspAttempt",
    "GraspDiagram",
    "GraspMotion",
    "GraspOptions",
    "GraspResult",
    "ImageYawToWorld",
    "LookImage",
    "MakeGraspDiagram",
    "NormalizedToImage",
    "RobotView",
    "RunGrasp",
]

N_DOFS = 3
"""The grasp path's DoFs: image x, image y and the gripper's image yaw."""


@dataclass
class GraspOptions:
    """Timing and geometry of a grasp episode (times in s, lengths in m).

    Attributes:
        capture_time: when the first image (and the camera pose) is latched.
        wait: from an attempt's capture to the tool leaving home.
        approach_duration: home -> above the path's start -> down to it (quintic blends); at
            2.5 s the tool reaches the start within 2 mm where nothing stands under it (at 1.5 s
            the differential IK's speed limits leave it 15-40 mm above).
        standoff: how far above the grasp height the approach comes down from.
        tau: duration T_f of the DMP (each way).
        approach_width, widen_distances: the finger opening (m) on the way in while the
            DMP's point is more than `widen_distances[0]` (m, on the table) from the path's
            end; it ramps open (GRIPPER_OPEN_WIDTH) until `widen_distances[1]` and stays open.
            Nearly closed fingers push the neighbours met on the way in aside; open ones would
            take them between them, where they push the target out of the jaws. The tips reach
            the target with PAD_SETBACK (42.5 mm) plus its footprint radius of the path to go,
            when they are open; a path that starts closer (the `straight` baseline's) opens
            sooner.
        close_duration: the finger command ramps from open to 0 over it.
        settle_duration: from the end of the ramp to the judgement, and from the reversed DMP's
            end to the retreat.
        lift_height, lift_duration: the lift after a grasp (quintic).
        hold_duration: the hold after the lift; the success is measured at its start and end.
        look_shift, look_duration: the look after the hold, when another attempt is left and
            the run has a target finder: the lifted hand carries back along its approach axis
            by `look_shift` over `look_duration` (quintic) between two images; 0 m: no look.
        aside_height, aside_duration, place_duration: setting aside what a hand seen without
            the target holds: it rises to `aside_height` above the grasp height
            (`lift_duration`; above the tallest object, a 20 cm bottle), carries it over the
            spot (`aside_duration`), comes down to `place_height` (`place_duration`), opens
            (`open_duration`) and goes home (the approach played backwards).
        place_height: the tool frame's height above the table top where it lets go (m): the
            grasp height and 1 cm, so that the object meets the table from 1 cm at most.
        look_fraction: the share of the hand's image shift the target's mask must follow for
            the look to see it held (`rgb2dmp.system.grasp_look.hand_followed`).
        open_duration: the command ramps back open over it before the reversed DMP.
        grasp_height: height of the tool frame (the finger tips' centre line) above the table
            top while grasping: the pads (20 mm tall) span 32-52 mm, across every ball's equator.
        empty_width: a finger opening under it after closing means the hand is empty.
        success_height: the target's lowest point must be this far above the table top.
        max_attempts: 1 or 2.
        n_path_samples: phases at which the result's paths are sampled.
        record_target_mask: also read each attempt's target mask from the label image (for
            the grasp demonstrations; off, the label image is never rendered).
    """

    capture_time: float = 0.0
    wait: float = 0.2
    approach_duration: float = 2.5
    standoff: float = 0.20
    tau: float = 3.0
    approach_width: float = 0.04
    widen_distances: tuple[float, float] = (0.12, 0.10)
    close_duration: float = 0.8
    settle_duration: float = 0.3
    lift_height: float = 0.10
    lift_duration: float = 1.0
    hold_duration: float = 1.0
    look_shift: float = 0.10
    look_duration: float = 1.0
    look_fraction: float = 0.5
    aside_height: float = 0.25
    aside_duration: float = 2.0
    place_duration: float = 1.5
    place_height: float = 0.052
    open_duration: float = 0.4
    grasp_height: float = 0.042
    empty_width: float = 0.02
    success_height: float = 0.05
    max_attempts: int = 2
    n_path_samples: int = 100
    record_target_mask: bool = False

    def Validate(self) -> None:
        """Raises ValueError naming the first bad field."""
        positive = (
            "approach_duration",
            "tau",
            "close_duration",
            "lift_duration",
            "open_duration",
            "look_duration",
            "aside_duration",
            "place_duration",
            "grasp_height",
            "place_height",
            "empty_width",
        )
        for name in positive:
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be > 0; got {value!r}")
        for name in (
            "capture_time",
            "wait",
            "standoff",
            "settle_duration",
            "lift_height",
            "look_shift",
            "aside_height",
        ):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be >= 0; got {value!r}")
        if not np.isfinite(self.hold_duration) or self.hold_duration < 0:
            raise ValueError(f"hold_duration must be >= 0; got {self.hold_duration!r}")
        if not 0.0 < self.look_fraction <= 1.0:
            raise ValueError(f"look_fraction must be in (0, 1]; got {self.look_fraction!r}")
        if not 0.0 < self.approach_width <= GRIPPER_OPEN_WIDTH:
            raise ValueError(
                f"approach_width must be in (0, {GRIPPER_OPEN_WIDTH}] m; "
                f"got {self.approach_width!r}"
            )
        distances = tuple(self.widen_distances)
        if len(distances) != 2 or not distances[0] > distances[1] >= 0.0:
            raise ValueError(
                f"widen_distances must be two distances a > b >= 0 (m); got {distances!r}"
            )
        if self.max_attempts not in (1, 2):
            raise ValueError(f"max_attempts must be 1 or 2; got {self.max_attempts!r}")
        if self.n_path_samples < 2:
            raise ValueError(f"n_path_samples must be >= 2; got {self.n_path_samples!r}")

    # Times of an attempt whose image is taken at t0.
    def FollowStart(self, t0: float) -> float:
        """When the DMP starts."""
        return t0 + self.wait + self.approach_duration

    def CloseStart(self, t0: float) -> float:
        """When the fingers start closing (the DMP's end)."""
        return self.FollowStart(t0) + self.tau

    def JudgeTime(self, t0: float) -> float:
        """When the robot reads its finger opening."""
        return self.CloseStart(t0) + self.close_duration + self.settle_duration

    def HoldStart(self, t0: float) -> float:
        """When the lift ends and the hold begins."""
        return self.JudgeTime(t0) + self.lift_duration

    def EndTime(self, t0: float) -> float:
        """When a held attempt ends."""
        return self.HoldStart(t0) + self.hold_duration

    def LookEnd(self, t0: float) -> float:
        """When the look's second image is taken (the first at EndTime)."""
        return self.EndTime(t0) + self.look_duration

    def ReleaseTime(self, t0: float, retract: str = "empty") -> float:
        """When the fingers start opening: at the path's end after a grasp judged empty by the
        opening (`retract` "empty"), over the set-aside spot after the look ("look")."""
        _CheckRetract(retract)
        if retract == "empty":
            return self.JudgeTime(t0)
        return self.LookEnd(t0) + self.lift_duration + self.aside_duration + self.place_duration

    def ReverseStart(self, t0: float) -> float:
        """When the reversed DMP starts, after a grasp judged empty by the opening."""
        return self.ReleaseTime(t0) + self.open_duration

    def RetreatEnd(self, t0: float, retract: str = "empty") -> float:
        """When the tool is back home after a retract (the next attempt's capture)."""
        if retract == "empty":
            return self.ReverseStart(t0) + self.tau + self.settle_duration + self.approach_duration
        return self.ReleaseTime(t0, retract) + self.open_duration + self.approach_duration


RETRACTS = ("empty", "look")
"""Why an attempt retracts: its fingers closed on nothing (they open and the DMP runs reversed),
or its look saw the target stay (what the hand holds is set aside)."""


def _CheckRetract(retract) -> None:
    if retract not in RETRACTS:
        raise ValueError(f"retract must be one of {list(RETRACTS)}; got {retract!r}")


class NormalizedToImage(LeafSystem):
    """A grasp DMP point (x / width, y / height, image yaw / 2 pi) -> pixels and radians.

    Input port: normalized (3). Output ports: pixel_xy (2, pixels), image_yaw (1, rad); both
    computed from the input only.
    """

    def __init__(self, width: float, height: float):
        super().__init__()
        scale = np.array([float(width), float(height), 2.0 * np.pi])
        self._input = self.DeclareVectorInputPort("normalized", BasicVector(3))
        only_input = {self._input.ticket()}
        self.DeclareVectorOutputPort(
            "pixel_xy",
            BasicVector(2),
            lambda c, o: o.SetFromVector(self._input.Eval(c)[:2] * scale[:2]),
            prerequisites_of_calc=only_input,
        )
        self.DeclareVectorOutputPort(
            "image_yaw",
            BasicVector(1),
            lambda c, o: o.SetFromVector(self._input.Eval(c)[2:] * scale[2]),
            prerequisites_of_calc=only_input,
        )


class ImageYawToWorld(LeafSystem):
    """The gripper's yaw in the image -> its world yaw about +z
    (`rgb2dmp.system.grasp_geometry.image_yaw_to_world`).

    Input ports: image_yaw (1, rad); X_WC (abstract RigidTransform, the camera pose).
    Output port: yaw_W (1, rad).
    """

    def __init__(self):
        super().__init__()
        self._yaw = self.DeclareVectorInputPort("image_yaw", BasicVector(1))
        self._X_WC = self.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform()))
        self.DeclareVectorOutputPort(
            "yaw_W",
            BasicVector(1),
            self._Calc,
            prerequisites_of_calc={self._yaw.ticket(), self._X_WC.ticket()},
        )

    def _Calc(self, context, output) -> None:
        R_WC = self._X_WC.Eval(context).rotation().matrix()
        output.SetFromVector(np.atleast_1d(image_yaw_to_world(self._yaw.Eval(context)[0], R_WC)))


class LabelToTargetMask(LeafSystem):
    """The target's pixels of a label image: the oracle mask of a perception's comparison run
    (never part of a shipped policy).

    Input port: label_image (ImageLabel16I). Output port: target_mask (ImageGrey8U of the same
    size, 255 where the label is `label`, else 0).
    """

    def __init__(self, label: int, width: int, height: int):
        super().__init__()
        self._label = int(label)
        self._input = self.DeclareAbstractInputPort(
            "label_image", AbstractValue.Make(ImageLabel16I(width, height))
        )
        self.DeclareAbstractOutputPort(
            "target_mask",
            lambda: AbstractValue.Make(ImageGrey8U(width, height)),
            self._Calc,
            prerequisites_of_calc={self._input.ticket()},
        )

    def _Calc(self, context, output) -> None:
        label = np.asarray(self._input.Eval(context).data[:, :, 0])
        image = output.get_mutable_value()
        image.resize(label.shape[1], label.shape[0])
        image.mutable_data[:, :, 0] = np.where(label == self._label, 255, 0).astype(np.uint8)


def _PlanarPose(p_W, yaw_W) -> RigidTransform:
    return RigidTransform(RotationMatrix(planar_tool_rotation(float(yaw_W))), p_W)


class GraspMotion(LeafSystem):
    """The tool's desired pose and finger opening over an attempt (see the module docstring).

    Numeric parameters (set by RunGrasp between attempts): [t0, retract, x, y]: the attempt's
    capture time (s), why it retracts (0: it does not; 1 + the index in RETRACTS: "empty" opens,
    runs the DMP reversed and goes home; "look" sets what it holds aside, its pads' centre at
    (x, y) on the table, m, world, and goes home).

    Input ports (points on the table top, m, world; yaws about +z, rad):
        p_W_path, yaw_path: the forward DMP's point.
        p_W_reverse, yaw_reverse: the reversed DMP's point.
        p_W_start, yaw_start: the path's start.
        p_W_end: the path's end.
    Output ports:
        X_WT: abstract RigidTransform of the tool frame, at the grasp height above the points.
        width_commanded (1, m): the finger opening command.
        follow_start_time, reverse_start_time (1, s): the DMP sources' start times (from the
            parameters only).

    Args:
        X_WT_home: the tool's home pose.
        table_top_z: height of the table top (m).
        options: the GraspOptions.
    """

    def __init__(self, X_WT_home: RigidTransform, table_top_z: float, options: GraspOptions):
        super().__init__()
        self._home = RigidTransform(X_WT_home)
        self._lift_W = np.array([0.0, 0.0, 1.0])
        self._height_W = np.array([0.0, 0.0, table_top_z + options.grasp_height])
        self._options = options
        self._place_z = table_top_z + options.place_height
        self._parameter = self.DeclareNumericParameter(
            BasicVector([options.capture_time, 0.0, 0.0, 0.0])
        )
        self._inputs = {
            name: self.DeclareVectorInputPort(name, BasicVector(size))
            for name, size in (
                ("p_W_path", 3),
                ("yaw_path", 1),
                ("p_W_reverse", 3),
                ("yaw_reverse", 1),
                ("p_W_start", 3),
                ("yaw_start", 1),
                ("p_W_end", 3),
            )
        }
        parameters_only = {self.all_parameters_ticket()}
        self.DeclareVectorOutputPort(
            "follow_start_time",
            BasicVector(1),
            lambda c, o: o.SetFromVector([options.FollowStart(self._T0(c))]),
            prerequisites_of_calc=parameters_only,
        )
        self.DeclareVectorOutputPort(
            "reverse_start_time",
            BasicVector(1),
            lambda c, o: o.SetFromVector([options.ReverseStart(self._T0(c))]),
            prerequisites_of_calc=parameters_only,
        )
        self.DeclareAbstractOutputPort(
            "X_WT", lambda: AbstractValue.Make(RigidTransform()), self._CalcPose
        )
        self.DeclareVectorOutputPort("width_commanded", BasicVector(1), self._CalcWidth)

    def _T0(self, context) -> float:
        return float(context.get_numeric_parameter(0).GetAtIndex(0))

    def _Retract(self, context) -> str | None:
        code = int(round(context.get_numeric_parameter(0).GetAtIndex(1)))
        return RETRACTS[code - 1] if code else None

    def SetAttempt(self, context, t0: float, retract: str | None = None, spot_xy=None) -> None:
        """Sets the attempt's capture time t0 (s), why it retracts (one of RETRACTS, or None: it
        does not) and, for "look", the spot (x, y) on the table it sets aside at (m, world), in
        this system's `context` (GetMyMutableContextFromRoot of a root context).

        Raises:
            ValueError: an unknown retract; "look" without a finite spot, or a spot without it.
        """
        code = 0
        if retract is not None:
            _CheckRetract(retract)
            code = 1 + RETRACTS.index(retract)
        spot = np.zeros(2) if spot_xy is None else np.asarray(spot_xy, dtype=float)
        if (retract == "look") != (spot_xy is not None):
            raise ValueError(
                f"a spot_xy goes with retract 'look' only; got {retract!r}, {spot_xy!r}"
            )
        if spot.shape != (2,) or not np.all(np.isfinite(spot)):
            raise ValueError(f"spot_xy must be 2 finite numbers (m); got {spot_xy!r}")
        context.get_mutable_numeric_parameter(0).SetFromVector([float(t0), float(code), *spot])

    def _Point(self, context, name: str) -> tuple[np.ndarray, float]:
        p = self._inputs[f"p_W_{name}"].Eval(context) + self._height_W
        p[2] = self._height_W[2]
        return p, float(self._inputs[f"yaw_{name}"].Eval(context)[0])

    def _Approach(self, t: float, t_begin: float, p_start, yaw_start, standoff) -> RigidTransform:
        """The approach home -> `standoff` above the start -> the start, at t (reversed for the
        retreat by the caller)."""
        o = self._options
        p = approach_position(
            t,
            self._home.translation(),
            p_start,
            self._lift_W,
            t_begin,
            o.approach_duration,
            standoff,
        )
        u = quintic_blend((t - t_begin) / o.approach_duration)
        R_start = RotationMatrix(planar_tool_rotation(yaw_start))
        q = self._home.rotation().ToQuaternion().slerp(u, R_start.ToQuaternion())
        return RigidTransform(RotationMatrix(q), p)

    def _Spot(self, context, yaw: float) -> np.ndarray:
        """Where the tool frame lets go after a "look": PAD_SETBACK in front of the spot along
        the approach axis (what the pads hold stands on the spot), at the place height (m)."""
        x, y = context.get_numeric_parameter(0).value()[2:4]
        ahead = PAD_SETBACK * np.array([np.cos(yaw), np.sin(yaw)])
        return np.array([x + ahead[0], y + ahead[1], self._place_z])

    def _Lifted(self, t: float, t0: float, retract: str | None, p, yaw, spot) -> RigidTransform:
        """After the judgement: the lift, the hold, the look's carry back along the approach
        axis and, after a look that saw the hand without the target, the rise, the carry over
        `spot` and the descent to it (until the release)."""
        o = self._options
        rise = o.lift_height * quintic_blend((t - o.JudgeTime(t0)) / o.lift_duration)
        carry = o.look_shift * quintic_blend((t - o.EndTime(t0)) / o.look_duration)
        back_W = -np.array([np.cos(yaw), np.sin(yaw), 0.0])
        p_lifted = p + rise * self._lift_W + carry * back_W
        t_seen = o.LookEnd(t0)
        if retract != "look" or t < t_seen:
            return _PlanarPose(p_lifted, yaw)
        high = p[2] + o.aside_height
        t_carry = t_seen + o.lift_duration
        t_lower = t_carry + o.aside_duration
        z = p_lifted[2] + (high - p_lifted[2]) * quintic_blend((t - t_seen) / o.lift_duration)
        if t >= t_lower:
            z = high + (spot[2] - high) * quintic_blend((t - t_lower) / o.place_duration)
        u = quintic_blend((t - t_carry) / o.aside_duration)
        xy = p_lifted[:2] + (spot[:2] - p_lifted[:2]) * u
        return _PlanarPose(np.array([xy[0], xy[1], z]), yaw)

    def _CalcPose(self, context, output) -> None:
        o, t, t0 = self._options, context.get_time(), self._T0(context)
        t_leave = t0 + o.wait
        retract = self._Retract(context)
        if retract == "look" and t >= o.ReleaseTime(t0, retract):
            yaw = self._Point(context, "path")[1]
            spot = self._Spot(context, yaw)
            t_open = o.ReleaseTime(t0, retract) + o.open_duration
            if t < t_open:
                output.set_value(_PlanarPose(spot, yaw))
            else:  # opened over the spot: up above the clutter, then home
                mirrored = 2.0 * t_open + o.approach_duration - t
                standoff = o.grasp_height + o.aside_height - o.place_height
                output.set_value(self._Approach(mirrored, t_open, spot, yaw, standoff))
            return
        if retract == "empty" and t >= o.ReleaseTime(t0, retract):
            t_reverse = o.ReverseStart(t0)
            if t < t_reverse:
                output.set_value(_PlanarPose(*self._Point(context, "path")))
            elif t < t_reverse + o.tau + o.settle_duration:
                output.set_value(_PlanarPose(*self._Point(context, "reverse")))
            else:
                # Settled at the start: the approach played backwards, up, then home.
                t_back = t_reverse + o.tau + o.settle_duration
                mirrored = 2.0 * t_back + o.approach_duration - t
                start = self._Point(context, "start")
                output.set_value(self._Approach(mirrored, t_back, *start, o.standoff))
            return
        if t <= t_leave:
            output.set_value(self._home)
        elif t < o.FollowStart(t0):
            output.set_value(self._Approach(t, t_leave, *self._Point(context, "start"), o.standoff))
        elif t < o.JudgeTime(t0):
            output.set_value(_PlanarPose(*self._Point(context, "path")))
        else:
            p, yaw = self._Point(context, "path")
            output.set_value(self._Lifted(t, t0, retract, p, yaw, self._Spot(context, yaw)))

    def _CalcWidth(self, context, output) -> None:
        o, t, t0 = self._options, context.get_time(), self._T0(context)
        if t < o.CloseStart(t0):  # nearly closed on the way in, open near the path's end
            far, near = o.widen_distances
            try:
                p, end = (self._inputs[f"p_W_{name}"].Eval(context) for name in ("path", "end"))
                u = np.clip((far - np.linalg.norm((end - p)[:2])) / (far - near), 0.0, 1.0)
            except InputError:  # no target found (non-finite weights): the episode ends here
                u = 0.0
            output.SetFromVector([o.approach_width + (GRIPPER_OPEN_WIDTH - o.approach_width) * u])
            return
        closing = np.clip((t - o.CloseStart(t0)) / o.close_duration, 0.0, 1.0)
        retract = self._Retract(context)
        if retract is not None and t >= o.ReleaseTime(t0, retract):
            t_release = o.ReleaseTime(t0, retract)
            closing = 1.0 - np.clip((t - t_release) / o.open_duration, 0.0, 1.0)
        output.SetFromVector([GRIPPER_OPEN_WIDTH * (1.0 - closing)])


@dataclass
class GraspDiagram:
    """A built grasp diagram and handles into it.

    Attributes:
        diagram: the Diagram.
        station: the station inside it.
        policy: the policy system.
        n_kernels: K of the policy's weights.
        options: the GraspOptions used.
        image_hold, pose_hold: the ZeroOrderHolds of the camera image and pose.
        mask_hold: the ZeroOrderHold of the oracle mask, for a policy with a "target_mask"
            input; else None.
        dmp, dmp_reverse: the forward and reversed DmpTrajectorySources (normalised units).
        motion: the GraspMotion system.
        width_hold: the ZeroOrderHold of the finger command (open in a new context).
        meshcat: the Meshcat visualised in, or None.
    """

    diagram: Diagram
    station: Station
    policy: LeafSystem
    n_kernels: int
    options: GraspOptions
    image_hold: ZeroOrderHold
    pose_hold: ZeroOrderHold
    mask_hold: ZeroOrderHold | None
    dmp: DmpTrajectorySource
    dmp_reverse: DmpTrajectorySource
    motion: GraspMotion
    width_hold: ZeroOrderHold
    meshcat: Meshcat | None = None

    @property
    def latches(self) -> list[ZeroOrderHold]:
        """The holds RunGrasp samples anew before a second attempt: the image's and, where
        there is one, the oracle mask's."""
        return [self.image_hold] + ([] if self.mask_hold is None else [self.mask_hold])

    @property
    def image_size_wh(self) -> tuple[int, int]:
        camera = self.station.info.camera_info
        return camera.width(), camera.height()

    def CreateContext(self) -> Context:
        """A default context, with the station's differential IK initialised and the fingers
        commanded open."""
        context = self.diagram.CreateDefaultContext()
        InitializeStationContext(self.station.info, context)
        self.width_hold.GetMyMutableContextFromRoot(context).SetDiscreteState([GRIPPER_OPEN_WIDTH])
        return context


def _AddImageToTable(builder, name, port, width, height, camera, plane, pose_hold, yaw=True):
    """Adds "<name>.to_image", "<name>.projection" and (with `yaw`) "<name>.yaw" for a
    normalised DMP point `port`; returns their (p_W, yaw_W) output ports (yaw_W None without)."""
    to_image = builder.AddNamedSystem(f"{name}.to_image", NormalizedToImage(width, height))
    projection = builder.AddNamedSystem(
        f"{name}.projection", ImageToPlaneProjection.FromCameraInfo(camera, *plane)
    )
    builder.Connect(port, to_image.get_input_port())
    builder.Connect(to_image.GetOutputPort("pixel_xy"), projection.GetInputPort("pixel_xy"))
    builder.Connect(pose_hold.get_output_port(), projection.GetInputPort("X_WC"))
    if not yaw:
        return projection.GetOutputPort("p_W"), None
    to_world = builder.AddNamedSystem(f"{name}.yaw", ImageYawToWorld())
    builder.Connect(to_image.GetOutputPort("image_yaw"), to_world.GetInputPort("image_yaw"))
    builder.Connect(pose_hold.get_output_port(), to_world.GetInputPort("X_WC"))
    return projection.GetOutputPort("p_W"), to_world.GetOutputPort("yaw_W")


def _AddTargetInputs(builder, station, policy, capture_time: float) -> ZeroOrderHold | None:
    """Connects a policy's "target_kind" (the scene's) and "target_mask" (the oracle mask,
    latched at `capture_time`) inputs where it has them; returns the mask's latch or None."""
    info = station.info
    if policy.HasInputPort("target_kind"):
        kind = builder.AddNamedSystem(
            "target_kind", ConstantValue(AbstractValue.Make(info.scene.target_kind))
        )
        builder.Connect(kind.get_output_port(), policy.GetInputPort("target_kind"))
    if not policy.HasInputPort("target_mask"):
        return None
    camera = info.camera_info
    body = info.plant.GetBodyByName(info.scene.target_name, info.scene_instance)
    to_mask = builder.AddNamedSystem(
        "oracle.target_mask",
        LabelToTargetMask(BodyLabel(info.plant, body), camera.width(), camera.height()),
    )
    builder.Connect(station.diagram.GetOutputPort("camera.label_image"), to_mask.get_input_port())
    mask = ImageGrey8U(camera.width(), camera.height())
    hold = AddLatch(
        builder, "oracle.target_mask_hold", mask, to_mask.get_output_port(), capture_time
    )
    builder.Connect(hold.get_output_port(), policy.GetInputPort("target_mask"))
    return hold


def MakeGraspDiagram(
    scenario: Scenario,
    policy: LeafSystem,
    meshcat: Meshcat | None = None,
    *,
    options: GraspOptions | None = None,
) -> GraspDiagram:
    """Builds the grasp diagram around the clutter station (see the module docstring).

    Args:
        scenario: a "clutter" scenario with a scene (copied by the station, never modified).
        policy: a LeafSystem with input "color_image" (ImageRgba8U) and output "weights"
            (3 K: x / width, y / height, image yaw / 2 pi); not yet part of any diagram. An
            input "target_kind" (abstract str) is given the scene's target kind; an input
            "target_mask" (ImageGrey8U) the target's pixels from the label image, latched with
            the colour image (the oracle masks of `GraspPerception`); an output "target_found"
            (1: 1.0 found) is read before each attempt (`RunGrasp`).
        meshcat: a Meshcat to visualise in, or None.
        options: GraspOptions; None for the defaults.

    Raises:
        ValueError: a scenario that is not a clutter task with a scene, a policy without the
            ports or with a weights size that is not 3 x K, bad options.
    """
    CheckSceneScenario(scenario, "clutter")
    n_kernels = PolicyKernels(policy, N_DOFS, "x, y and yaw")
    options = CheckedOptions(options, GraspOptions)

    station = MakeStation(scenario, meshcat)
    info = station.info
    camera = info.camera_info
    width, height = camera.width(), camera.height()
    plane = (info.scene.task_plane_point_W, info.scene.task_plane_normal_W)

    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    # Sampled once by the simulation; RunGrasp writes the second image.
    image_hold, pose_hold = AddCameraLatches(builder, station, options.capture_time)
    weights = AddPolicy(builder, policy, image_hold)
    mask_hold = _AddTargetInputs(builder, station, policy, options.capture_time)

    motion = builder.AddNamedSystem(
        "grasp_motion", GraspMotion(info.X_WT_home, info.scene.table_top_z, options)
    )
    dmp = builder.AddNamedSystem("dmp", DmpTrajectorySource(N_DOFS, n_kernels, options.tau))
    dmp_reverse = builder.AddNamedSystem(
        "dmp.reverse", DmpTrajectorySource(N_DOFS, n_kernels, options.tau, reverse=True)
    )
    endpoints = builder.AddNamedSystem("dmp.endpoints", PathEndpoints(N_DOFS, n_kernels))
    for system in (dmp, dmp_reverse, endpoints):
        builder.Connect(weights, system.GetInputPort("weights"))
    builder.Connect(motion.GetOutputPort("follow_start_time"), dmp.GetInputPort("start_time"))
    builder.Connect(
        motion.GetOutputPort("reverse_start_time"), dmp_reverse.GetInputPort("start_time")
    )
    for name, port in (
        ("path", dmp.GetOutputPort("position")),
        ("reverse", dmp_reverse.GetOutputPort("position")),
        ("start", endpoints.GetOutputPort("start")),
    ):
        p_W, yaw_W = _AddImageToTable(builder, name, port, width, height, camera, plane, pose_hold)
        builder.Connect(p_W, motion.GetInputPort(f"p_W_{name}"))
        builder.Connect(yaw_W, motion.GetInputPort(f"yaw_{name}"))
    p_W_end, _ = _AddImageToTable(
        builder,
        "end",
        endpoints.GetOutputPort("end"),
        width,
        height,
        camera,
        plane,
        pose_hold,
        yaw=False,
    )
    builder.Connect(p_W_end, motion.GetInputPort("p_W_end"))
    builder.Connect(
        motion.GetOutputPort("X_WT"), station.diagram.GetInputPort("tool_arm.desired_pose")
    )
    # The finger command at the differential IK's rate, not at every plant step.
    width_hold = builder.AddNamedSystem(
        "tool_gripper.command_hold", ZeroOrderHold(scenario.diff_ik.time_step, 1)
    )
    builder.Connect(motion.GetOutputPort("width_commanded"), width_hold.get_input_port())
    builder.Connect(
        width_hold.get_output_port(), station.diagram.GetInputPort("tool_gripper.width_commanded")
    )
    ExportStationOutputs(
        builder,
        station,
        (
            "camera.rgb_image",
            "camera.label_image",
            "camera.X_WC",
            "tool_arm.X_WT",
            "tool_gripper.width_measured",
            "tool_gripper.state_estimated",
            "camera_arm.position_measured",
            "tool_arm.position_measured",
        ),
        image_hold,
        pose_hold,
    )
    diagram = builder.Build()
    diagram.set_name("grasp")
    return GraspDiagram(
        diagram=diagram,
        station=station,
        policy=policy,
        n_kernels=n_kernels,
        options=options,
        image_hold=image_hold,
        pose_hold=pose_hold,
        mask_hold=mask_hold,
        dmp=dmp,
        dmp_reverse=dmp_reverse,
        motion=motion,
        width_hold=width_hold,
        meshcat=meshcat,
    )


@dataclass
class GraspAttempt:
    """One attempt of a grasp episode.

    Attributes:
        t0: its capture time (s).
        weights: the policy's W, shape (3, K) (x / width, y / height, image yaw / 2 pi).
        path_px: the path W phi(s) in pixels and its image yaw (rad), shape (N, 3).
        path_W: the path's points on the table top (m, world), shape (N, 3).
        width_closed: the finger opening the robot read after closing (m).
        held: the robot's judgement: width_closed >= empty_width.
        success: the ground truth's at the end of the hold (only for a held attempt; False
            otherwise).
        slip: the target's displacement in the tool frame from the judgement to the end of the
            hold (m); None when not held.
        followed: the look's share of the hand's image shift the target's mask followed
            (`hand_followed`); None when the robot did not look or could not tell.
        seen_held: the look's verdict (`rgb2dmp.system.grasp_look.look_verdict`); None when
            the robot did not look or could not tell (then the opening's judgement stands).
        set_aside: where a hand seen without the target set what it held down, (x, y) on the
            table (m, world): a free spot, or where the pads closed when the image showed none;
            None when it did not.
        image: the RGB image the policy saw, uint8, shape (H, W, 3).
        target_mask: the target's pixels in that image (ground truth: the label image read
            with it, a plant step after the first image's latch), bool, shape (H, W); None
            unless GraspOptions.record_target_mask.
    """

    t0: float
    weights: np.ndarray
    path_px: np.ndarray
    path_W: np.ndarray
    width_closed: float
    held: bool
    success: bool
    slip: float | None
    image: np.ndarray
    target_mask: np.ndarray | None
    followed: float | None = None
    seen_held: bool | None = None
    set_aside: np.ndarray | None = None


@dataclass
class GraspResult:
    """The outcome of one grasp episode.

    Attributes:
        success: the target grasped and held (ground truth) within the allowed attempts.
        success_attempt: 1 or 2, or None on failure.
        failure: None on success, else why: "target toppled", "target left the table",
            "target dropped" (held by the robot's judgement, not by the ground truth),
            "empty grasp" (the last attempt's fingers closed on nothing) or "target not found"
            (the policy's "target_found" output was 0 before an attempt: no attempt is run).
        attempts: the attempts run.
        target_height: the target's lowest point above the table top at the end (m).
        image_after: the RGB image at the end, uint8, shape (H, W, 3).
        timing: wall-clock times (perception summed over the attempts).
        record_html: the Meshcat recording written, or None.
    """

    success: bool
    success_attempt: int | None
    failure: str | None
    attempts: list[GraspAttempt]
    target_height: float
    image_after: np.ndarray
    timing: EpisodeTiming = field(default_factory=EpisodeTiming)
    record_html: str | None = None


def _Path(grasp: GraspDiagram, weights: np.ndarray, X_WC: RigidTransform):
    """(path_px with image yaw, shape (N, 3); path_W on the table top, shape (N, 3))."""
    width, height = grasp.image_size_wh
    s = np.linspace(0.0, 1.0, grasp.options.n_path_samples)
    path = (weights @ kernel_matrix(s, grasp.n_kernels)).T * np.array([width, height, 2 * np.pi])
    info = grasp.station.info
    path_W = ProjectPixelPath(
        path[:, :2],
        info.camera_info,
        X_WC,
        info.scene.task_plane_point_W,
        info.scene.task_plane_normal_W,
    )
    return path, path_W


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
        self.robot = RobotModel.FromScenario(info.scenario)
        self.camera_info = info.camera_info
        self.target_kind = str(info.scene.target_kind)
        self.table_top_z = float(info.scene.table_top_z)
        self.table_area = TableArea(info.scene)

    def Rgb(self, context) -> np.ndarray:
        """The camera's current colour image, uint8 (H, W, 3)."""
        return Rgb(self._port["camera.rgb_image"].Eval(context))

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


@dataclass
class LookImage:
    """What the look finds in one camera image.

    Attributes:
        target: the target's mask, bool (H, W), or None where it finds none.
        occupied: bool (H, W): the pixels that show an object or the robot (not free table).
    """

    target: np.ndarray | None
    occupied: np.ndarray


TargetFinder = Callable[[Context], LookImage]
"""The look's finder: a LookImage of the camera's current image of a root context
(`rgb2dmp.diagrams.grasp.target_finders`)."""


def _HandPixel(view: RobotView, context) -> np.ndarray:
    """Where the tool frame's origin appears in the camera's current image (pixels), from the
    arm's kinematics and the camera's pose."""
    p_WT = view.X_WT(context).translation()
    intrinsics = intrinsics_from_camera_info(view.camera_info)
    return project_world_to_pixel(p_WT, *intrinsics, view.X_WC(context))


def _Look(view: RobotView, simulator, context, find_target: TargetFinder, t_end: float, timing):
    """The look after the hold: an image, the carry back until `t_end` (s), another image;
    returns `hand_followed` of the target's masks in them and the second LookImage (the
    finder's time is added to `timing.perception`)."""

    def Seen():
        start = time.perf_counter()
        seen = find_target(context)
        timing.perception += time.perf_counter() - start
        return seen, _HandPixel(view, context)

    before, hand_before = Seen()
    simulator.AdvanceTo(t_end)
    after, hand_after = Seen()
    return hand_followed(before.target, after.target, hand_after - hand_before), after


def _SeenXY(view: RobotView, context, mask, height: float) -> np.ndarray | None:
    """Where the ray through a mask's centroid in the camera's current image meets the
    horizontal plane at `height` (m, world z): its xy (m), or None for no mask."""
    centroid = mask_centroid(mask)
    if centroid is None:
        return None
    plane = ([0.0, 0.0, float(height)], [0.0, 0.0, 1.0])
    X_WC = view.X_WC(context)
    return project_pixel_to_plane_with_camera_info(centroid, view.camera_info, X_WC, *plane)[:2]


def _SetAsideSpot(view: RobotView, context, seen: LookImage, target_xy) -> np.ndarray | None:
    """`set_aside_spot` in the look's second image, away from the target at `target_xy`, the
    hand where it is now."""
    return set_aside_spot(
        seen.occupied,
        intrinsics_from_camera_info(view.camera_info),
        view.X_WC(context),
        view.table_top_z,
        view.table_area,
        target_xy,
        view.X_WT(context).translation()[:2],
        view.robot.tool_arm_X_WB.translation()[:2],
    )


def RunGrasp(
    grasp: GraspDiagram,
    *,
    configure: Callable[[Context], None] | None = None,
    replan: Callable[[Context], None] | None = None,
    find_target: TargetFinder | None = None,
    record_html: str | Path | None = None,
) -> GraspResult:
    """Simulates one grasp episode of a built grasp diagram in a fresh context.

    Args:
        grasp: the diagram (reusable: every call starts from its default context).
        configure: called with the fresh root context before the simulation starts (e.g. to
            set a fixed-weights policy's weights).
        replan: called with the root context before a second attempt's perception, after its
            new image is latched (a ground-truth policy replans on the changed scene there; a
            network predicts from the new image without it).
        find_target: the look's target finder; None: no look (the finger opening alone
            judges the grasp).
        record_html: write the Meshcat recording to this HTML file; needs a Meshcat.

    Returns:
        The GraspResult.

    Raises:
        ValueError: `record_html` without a Meshcat; non-finite weights.
    """
    options, diagram = grasp.options, grasp.diagram
    info = grasp.station.info
    timing = EpisodeTiming()
    start = time.perf_counter()
    context, simulator = StartEpisode(grasp, configure, record_html, "MakeGraspDiagram")
    judge = GraspJudge(info)
    view = RobotView(grasp)
    motion_context = grasp.motion.GetMyMutableContextFromRoot(context)
    policy_context = grasp.policy.GetMyContextFromRoot(context)

    attempts: list[GraspAttempt] = []
    t0 = options.capture_time
    t_sim = time.perf_counter()
    simulator.AdvanceTo(t0 + info.plant.time_step())  # the latch samples the first image
    timing.capture = time.perf_counter() - t_sim
    failure = "empty grasp"
    for attempt in range(1, options.max_attempts + 1):
        if attempt > 1:
            for hold in grasp.latches:
                hold_context = hold.GetMyMutableContextFromRoot(context)
                value = hold.get_input_port().Eval(hold_context)
                hold_context.SetAbstractState(0, value)
            if replan is not None:
                replan(context)
        t_percept = time.perf_counter()
        weights = np.array(diagram.GetOutputPort("policy.weights").Eval(context), dtype=float)
        found = not grasp.policy.HasOutputPort("target_found") or bool(
            grasp.policy.GetOutputPort("target_found").Eval(policy_context)[0] > 0.5
        )
        timing.perception += time.perf_counter() - t_percept
        if not found:
            failure = "target not found"
            break
        weights = weights.reshape(N_DOFS, grasp.n_kernels)
        if not np.all(np.isfinite(weights)):
            raise ValueError(f"policy {grasp.policy.get_name()!r} output non-finite weights")
        X_WC = diagram.GetOutputPort("camera.X_WC_captured").Eval(context)
        image_seen = Rgb(diagram.GetOutputPort("camera.rgb_image_captured").Eval(context))
        target_mask = (
            judge.Mask(diagram.GetOutputPort("camera.label_image").Eval(context))
            if options.record_target_mask
            else None
        )
        path_px, path_W = _Path(grasp, weights, X_WC)

        simulator.AdvanceTo(options.JudgeTime(t0))
        width_closed = view.FingerWidth(context)
        held = width_closed >= options.empty_width
        record = GraspAttempt(
            t0, weights, path_px, path_W, width_closed, held, False, None, image_seen, target_mask
        )
        attempts.append(record)
        last = attempt == options.max_attempts
        if held:
            p_before = judge.InTool(context)
            simulator.AdvanceTo(options.HoldStart(t0))
            lifted = judge.Held(context, options.success_height)
            simulator.AdvanceTo(options.EndTime(t0))
            record.slip = float(np.linalg.norm(judge.InTool(context) - p_before))
            record.success = lifted and judge.Held(context, options.success_height)
            failure = None if record.success else (judge.Failure(context) or "target dropped")
            if last or find_target is None or options.look_shift == 0:
                break
            record.followed, seen = _Look(
                view, simulator, context, find_target, options.LookEnd(t0), timing
            )
            yaw_W = float(image_yaw_to_world(path_px[-1, 2], X_WC.rotation().matrix()))
            pads_W = path_W[-1, :2] - PAD_SETBACK * np.array([np.cos(yaw_W), np.sin(yaw_W)])
            p_WT = view.X_WT(context).translation()
            hand_W = p_WT[:2] - PAD_SETBACK * np.array([np.cos(yaw_W), np.sin(yaw_W)])
            target_xy = _SeenXY(view, context, seen.target, view.table_top_z)
            record.seen_held = look_verdict(
                record.followed,
                options.look_fraction,
                _SeenXY(view, context, seen.target, p_WT[2]),
                target_xy,
                hand_W,
                pads_W,
            )
            if record.seen_held is not False:
                break
            # Seen without the target: what it holds goes to a free spot (or back where it was).
            retract = "look"
            spot = _SetAsideSpot(view, context, seen, target_xy)
            record.set_aside = pads_W if spot is None else spot
        else:
            failure = judge.Failure(context) or "empty grasp"
            if failure != "empty grasp" or last:
                break
            retract = "empty"
        spot_xy = record.set_aside if retract == "look" else None
        grasp.motion.SetAttempt(motion_context, t0, retract=retract, spot_xy=spot_xy)
        simulator.AdvanceTo(options.RetreatEnd(t0, retract))
        t0 = options.RetreatEnd(t0, retract)
        grasp.motion.SetAttempt(motion_context, t0)
        if retract == "look" and judge.Failure(context):
            failure = judge.Failure(context)
            break
    timing.simulation = time.perf_counter() - t_sim - timing.perception - timing.capture

    t_render = time.perf_counter()
    image_after = Rgb(diagram.GetOutputPort("camera.rgb_image").Eval(context))
    timing.rendering = time.perf_counter() - t_render
    written = WriteEpisodeRecording(grasp.meshcat, record_html)
    timing.total = time.perf_counter() - start
    timing.simulated = context.get_time()
    success = failure is None
    return GraspResult(
        success=success,
        success_attempt=len(attempts) if success else None,
        failure=failure,
        attempts=attempts,
        target_height=judge.Height(context),
        image_after=image_after,
        timing=timing,
        record_html=written,
    )
