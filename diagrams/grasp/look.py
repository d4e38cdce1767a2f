"""The look after a held grasp: fingers that hold something may hold a neighbour, so the robot
takes an image, carries the lifted hand back along its approach axis (`GraspOptions.look_shift`),
takes another and asks whether the target's mask followed the hand's image shift (held) or stayed
on the table where the pads closed (left behind; anything else leaves the judgement to the finger
opening: `rgb2dmp.system.grasp_look.look_verdict`). Seen left behind, the hand holds something
else: it sets it aside on a spot of free table seen in the second image (`set_aside_spot`).

The look reads a `RobotView` and the motion's pads (`GraspMotion.PadsXY`), never the ground truth.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Context

from rgb2dmp.diagrams.episodes.timing import EpisodeTiming
from rgb2dmp.diagrams.grasp.diagram import GraspDiagram
from rgb2dmp.diagrams.grasp.robot_view import RobotView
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

__all__ = ["Look", "LookImage", "LookVerdict", "TargetFinder"]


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


@dataclass(frozen=True)
class LookVerdict:
    """What the look saw.

    Attributes:
        followed: the share of the hand's image shift the target's mask followed
            (`hand_followed`); None when the look could not tell.
        seen_held: True (held), False (left behind) or None (the look cannot tell: the finger
            opening's judgement stands), `look_verdict`.
        aside_xy: where the hand sets what it holds down when seen without the target, (x, y)
            on the table (m, world): a free spot, or where the pads closed when the image shows
            none; None otherwise.
    """

    followed: float | None
    seen_held: bool | None
    aside_xy: np.ndarray | None


def _HandPixel(view: RobotView, context) -> np.ndarray:
    """Where the tool frame's origin appears in the camera's current image (pixels), from the
    arm's kinematics and the camera's pose."""
    p_WT = view.X_WT(context).translation()
    intrinsics = intrinsics_from_camera_info(view.camera_info)
    return project_world_to_pixel(p_WT, *intrinsics, view.X_WC(context))


def Look(
    grasp: GraspDiagram,
    view: RobotView,
    simulator,
    context: Context,
    find_target: TargetFinder,
    t0: float,
    timing: EpisodeTiming,
) -> LookVerdict:
    """The look after the hold of the attempt captured at `t0` (s), from its `end_time`: an
    image, the carry back until `look_end` (advancing `simulator`), another image, and their
    verdict; the finder's time is added to `timing.perception`."""
    motion = grasp.motion
    motion_context = motion.GetMyContextFromRoot(context)

    def Seen():
        start = time.perf_counter()
        seen = find_target(context)
        timing.perception += time.perf_counter() - start
        return seen, _HandPixel(view, context)

    before, hand_before = Seen()
    simulator.AdvanceTo(grasp.options.look_end(t0))
    after, hand_after = Seen()
    followed = hand_followed(before.target, after.target, hand_after - hand_before)
    closed_xy = motion.GetOutputPort("pads_xy").Eval(motion_context)  # the DMP has ended
    p_WT = view.X_WT(context).translation()
    target_xy = _SeenXY(view, context, after.target, view.table_top_z)
    seen_held = look_verdict(
        followed,
        grasp.options.look_fraction,
        _SeenXY(view, context, after.target, p_WT[2]),
        target_xy,
        motion.PadsXY(motion_context, p_WT),
        closed_xy,
    )
    if seen_held is not False:
        return LookVerdict(followed, seen_held, None)
    spot = _SetAsideSpot(view, context, after, target_xy)
    return LookVerdict(followed, False, closed_xy if spot is None else spot)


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
