"""The tool's motion over a grasp attempt: GraspMotion, the state machine that turns the DMP's
points on the table into the tool's desired pose and finger opening, and the small systems that
bring the DMP's normalised image points onto the table for it.

GraspMotion follows the attempt it is given (an `AttemptStart`, an abstract parameter set by
`rgb2dmp.diagrams.grasp.attempts.RunGrasp` between attempts) along the timeline of
`GraspOptions` (`rgb2dmp.diagrams.grasp.options`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from rgb2dmp.diagrams.grasp.options import GraspOptions, Retract, check_retract
from rgb2dmp.diagrams.station.grippers import GRIPPER_OPEN_WIDTH, PAD_SETBACK
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.grasp_geometry import image_yaw_to_world, planar_tool_rotation
from rgb2dmp.system.tool_motion import approach_position, quintic_blend

__all__ = ["AttemptStart", "GraspMotion", "ImageYawToWorld", "NormalizedToImage"]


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


def _planar_pose(p_W, yaw_W) -> RigidTransform:
    return RigidTransform(RotationMatrix(planar_tool_rotation(float(yaw_W))), p_W)


def _ahead(yaw_W: float) -> np.ndarray:
    """From the pads' centre to the tool frame on the table (m, xy): PAD_SETBACK along the
    approach at world yaw `yaw_W` (rad)."""
    return PAD_SETBACK * np.array([np.cos(yaw_W), np.sin(yaw_W)])


@dataclass(frozen=True)
class AttemptStart:
    """The attempt GraspMotion runs.

    Attributes:
        t0: the attempt's capture time (s).
        retract: None (it does not retract: a held grasp lifts and holds, an empty one stays
            closed at the path's end) or why it retracts.
        aside_xy: with Retract.LOOK, where the pads' centre sets what the hand holds down,
            (x, y) on the table (m, world); else None.

    Raises:
        ValueError: a non-finite t0; a retract that is not a Retract; an aside_xy without
            Retract.LOOK, or Retract.LOOK without one; an aside_xy that is not 2 finite numbers.
    """

    t0: float
    retract: Retract | None = None
    aside_xy: tuple[float, float] | None = None

    def __post_init__(self):
        if not np.isfinite(self.t0):
            raise ValueError(f"t0 must be a finite time (s); got {self.t0!r}")
        object.__setattr__(self, "t0", float(self.t0))
        if self.retract is not None:
            check_retract(self.retract)
        if (self.retract is Retract.LOOK) != (self.aside_xy is not None):
            raise ValueError(
                f"an aside_xy goes with Retract.LOOK only; got {self.retract!r}, {self.aside_xy!r}"
            )
        if self.aside_xy is not None:
            xy = np.asarray(self.aside_xy, dtype=float)
            if xy.shape != (2,) or not np.all(np.isfinite(xy)):
                raise ValueError(f"aside_xy must be 2 finite numbers (m); got {self.aside_xy!r}")
            object.__setattr__(self, "aside_xy", (float(xy[0]), float(xy[1])))


class GraspMotion(LeafSystem):
    """The tool's desired pose and finger opening over an attempt (`GraspOptions`'s timeline).

    Abstract parameter: the AttemptStart it runs (`SetAttempt`; by default the first attempt,
    captured at `options.capture_time`, not retracting).

    Input ports (points on the table top, m, world; yaws about +z, rad):
        p_W_path, yaw_path: the forward DMP's point.
        p_W_reverse, yaw_reverse: the reversed DMP's point.
        p_W_start, yaw_start: the path's start.
        p_W_end: the path's end.
    Output ports:
        X_WT: abstract RigidTransform of the tool frame, at the grasp height above the points.
        width_commanded (1, m): the finger opening command.
        follow_start_time, reverse_start_time (1, s): the DMP sources' start times (from the
            parameter only).
        pads_xy (2, m, world): the pads' centre under the DMP's point (`PadsXY`); once the DMP
            has ended, where the fingers close.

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
        self._attempt = self.DeclareAbstractParameter(
            AbstractValue.Make(AttemptStart(options.capture_time))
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
            lambda c, o: o.SetFromVector([options.follow_start(self.Attempt(c).t0)]),
            prerequisites_of_calc=parameters_only,
        )
        self.DeclareVectorOutputPort(
            "reverse_start_time",
            BasicVector(1),
            lambda c, o: o.SetFromVector([options.reverse_start(self.Attempt(c).t0)]),
            prerequisites_of_calc=parameters_only,
        )
        self.DeclareAbstractOutputPort(
            "X_WT", lambda: AbstractValue.Make(RigidTransform()), self._CalcPose
        )
        self.DeclareVectorOutputPort("width_commanded", BasicVector(1), self._CalcWidth)
        self.DeclareVectorOutputPort(
            "pads_xy",
            BasicVector(2),
            lambda c, o: o.SetFromVector(self.PadsXY(c, self._inputs["p_W_path"].Eval(c))),
            prerequisites_of_calc={self._inputs[n].ticket() for n in ("p_W_path", "yaw_path")},
        )

    def Attempt(self, context) -> AttemptStart:
        """The AttemptStart in this system's `context`."""
        return context.get_abstract_parameter(self._attempt).get_value()

    def SetAttempt(self, context, attempt: AttemptStart) -> None:
        """Sets the AttemptStart to run in this system's `context` (GetMyMutableContextFromRoot
        of a root context).

        Raises:
            ValueError: `attempt` is not an AttemptStart.
        """
        if not isinstance(attempt, AttemptStart):
            raise ValueError(f"attempt must be an AttemptStart; got {attempt!r}")
        context.get_mutable_abstract_parameter(self._attempt).set_value(attempt)

    def PadsXY(self, context, p_WT) -> np.ndarray:
        """The pads' centre (x, y on the table, m, world) of a tool frame at `p_WT` (m, world)
        approaching along the DMP's yaw: PAD_SETBACK behind it."""
        yaw = float(self._inputs["yaw_path"].Eval(context)[0])
        return np.asarray(p_WT)[:2] - _ahead(yaw)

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

    def _Spot(self, attempt: AttemptStart, yaw: float) -> np.ndarray:
        """Where the tool frame lets go after a Retract.LOOK: PAD_SETBACK in front of
        `attempt.aside_xy` along the approach axis (what the pads hold stands on the spot), at
        the place height (m)."""
        x, y = attempt.aside_xy
        ahead = _ahead(yaw)
        return np.array([x + ahead[0], y + ahead[1], self._place_z])

    def _Lifted(self, t: float, attempt: AttemptStart, p, yaw) -> RigidTransform:
        """After the judgement: the lift, the hold, the look's carry back along the approach
        axis and, after a look that saw the hand without the target, the rise, the carry over
        the set-aside spot and the descent to it (until the release)."""
        o, t0 = self._options, attempt.t0
        rise = o.lift_height * quintic_blend((t - o.judge_time(t0)) / o.lift_duration)
        carry = o.look_shift * quintic_blend((t - o.end_time(t0)) / o.look_duration)
        back_W = -np.array([np.cos(yaw), np.sin(yaw), 0.0])
        p_lifted = p + rise * self._lift_W + carry * back_W
        t_seen = o.look_end(t0)
        if attempt.retract is not Retract.LOOK or t < t_seen:
            return _planar_pose(p_lifted, yaw)
        spot = self._Spot(attempt, yaw)
        high = p[2] + o.aside_height
        t_carry = t_seen + o.lift_duration
        t_lower = t_carry + o.aside_duration
        z = p_lifted[2] + (high - p_lifted[2]) * quintic_blend((t - t_seen) / o.lift_duration)
        if t >= t_lower:
            z = high + (spot[2] - high) * quintic_blend((t - t_lower) / o.place_duration)
        u = quintic_blend((t - t_carry) / o.aside_duration)
        xy = p_lifted[:2] + (spot[:2] - p_lifted[:2]) * u
        return _planar_pose(np.array([xy[0], xy[1], z]), yaw)

    def _CalcPose(self, context, output) -> None:
        o, t, attempt = self._options, context.get_time(), self.Attempt(context)
        t0, retract = attempt.t0, attempt.retract
        t_leave = t0 + o.wait
        if retract is Retract.LOOK and t >= o.release_time(t0, retract):
            yaw = self._Point(context, "path")[1]
            spot = self._Spot(attempt, yaw)
            t_open = o.release_time(t0, retract) + o.open_duration
            if t < t_open:
                output.set_value(_planar_pose(spot, yaw))
            else:  # opened over the spot: up above the clutter, then home
                mirrored = 2.0 * t_open + o.approach_duration - t
                standoff = o.grasp_height + o.aside_height - o.place_height
                output.set_value(self._Approach(mirrored, t_open, spot, yaw, standoff))
            return
        if retract is Retract.EMPTY and t >= o.release_time(t0, retract):
            t_reverse = o.reverse_start(t0)
            if t < t_reverse:
                output.set_value(_planar_pose(*self._Point(context, "path")))
            elif t < t_reverse + o.tau + o.settle_duration:
                output.set_value(_planar_pose(*self._Point(context, "reverse")))
            else:
                # Settled at the start: the approach played backwards, up, then home.
                t_back = t_reverse + o.tau + o.settle_duration
                mirrored = 2.0 * t_back + o.approach_duration - t
                start = self._Point(context, "start")
                output.set_value(self._Approach(mirrored, t_back, *start, o.standoff))
            return
        if t <= t_leave:
            output.set_value(self._home)
        elif t < o.follow_start(t0):
            output.set_value(self._Approach(t, t_leave, *self._Point(context, "start"), o.standoff))
        elif t < o.judge_time(t0):
            output.set_value(_planar_pose(*self._Point(context, "path")))
        else:
            output.set_value(self._Lifted(t, attempt, *self._Point(context, "path")))

    def _CalcWidth(self, context, output) -> None:
        o, t, attempt = self._options, context.get_time(), self.Attempt(context)
        t0 = attempt.t0
        if t < o.close_start(t0):  # nearly closed on the way in, open near the path's end
            far, near = o.widen_distances
            try:
                p, end = (self._inputs[f"p_W_{name}"].Eval(context) for name in ("path", "end"))
                u = np.clip((far - np.linalg.norm((end - p)[:2])) / (far - near), 0.0, 1.0)
            except InputError:  # no target found (non-finite weights): the episode ends here
                u = 0.0
            output.SetFromVector([o.approach_width + (GRIPPER_OPEN_WIDTH - o.approach_width) * u])
            return
        closing = np.clip((t - o.close_start(t0)) / o.close_duration, 0.0, 1.0)
        retract = attempt.retract
        if retract is not None and t >= o.release_time(t0, retract):
            t_release = o.release_time(t0, retract)
            closing = 1.0 - np.clip((t - t_release) / o.open_duration, 0.0, 1.0)
        output.SetFromVector([GRIPPER_OPEN_WIDTH * (1.0 - closing)])
