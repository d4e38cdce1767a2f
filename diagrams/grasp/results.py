"""What a grasp episode reports: each attempt (`GraspAttempt`) and the outcome (`GraspResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rgb2dmp.diagrams.episodes.timing import EpisodeTiming

__all__ = ["GraspAttempt", "GraspResult"]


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
        success: the ground truth's through the hold (`rgb2dmp.diagrams.grasp.judge.
            GraspJudge.HoldFault` every `HOLD_CHECK_PERIOD`; only for a held attempt; False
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
            "target toppled between the fingers" (held high enough, tilted over
            `UPRIGHT_DEG`), "target dropped" (held by the robot's judgement, not by the ground
            truth through the hold),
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
