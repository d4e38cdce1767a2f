"""A grasp episode's options and its attempt's timeline (times in s from the attempt's capture
t0, lengths in m).

One attempt: the tool waits at home (out of the camera's view) while the image is taken; it
moves above the path's start and comes down to the grasp height there (`approach_position`),
follows the DMP (pushing the clutter aside) with its approach axis horizontal along the DMP's
yaw, its fingers nearly closed on the way in and open before they reach the target
(`widen_distances`), closes its fingers (the command ramps to 0; each finger's PD saturates at
40 N) and settles. Then the robot judges its grasp from its finger opening: fingers that closed
past `empty_width` hold nothing. Holding something: lift `lift_height`, hold, and with another
attempt left look (`look_shift`). Empty: open, run the DMP reversed back to the path's start and
go home (`Retract.EMPTY`). Seen without the target after the look: set what the hand holds
aside and go home (`Retract.LOOK`). The next attempt's image is taken at `retreat_end`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from rgb2dmp.diagrams.station.grippers import GRIPPER_OPEN_WIDTH

__all__ = ["check_retract", "GraspOptions", "Retract"]


class Retract(Enum):
    """Why an attempt retracts before the next one."""

    EMPTY = "empty"
    """Its fingers closed on nothing: they open, the DMP runs reversed to the path's start and
    the tool goes home."""
    LOOK = "look"
    """Its look saw the target stay on the table: the hand sets what it holds aside and goes
    home."""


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
        hold_duration: the hold after the lift; the success is checked through it
            (`rgb2dmp.diagrams.grasp.attempts.HOLD_CHECK_PERIOD`).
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

    def validate(self) -> None:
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
    def follow_start(self, t0: float) -> float:
        """When the DMP starts."""
        return t0 + self.wait + self.approach_duration

    def close_start(self, t0: float) -> float:
        """When the fingers start closing (the DMP's end)."""
        return self.follow_start(t0) + self.tau

    def judge_time(self, t0: float) -> float:
        """When the robot reads its finger opening."""
        return self.close_start(t0) + self.close_duration + self.settle_duration

    def hold_start(self, t0: float) -> float:
        """When the lift ends and the hold begins."""
        return self.judge_time(t0) + self.lift_duration

    def end_time(self, t0: float) -> float:
        """When a held attempt ends."""
        return self.hold_start(t0) + self.hold_duration

    def look_end(self, t0: float) -> float:
        """When the look's second image is taken (the first at EndTime)."""
        return self.end_time(t0) + self.look_duration

    def release_time(self, t0: float, retract: Retract = Retract.EMPTY) -> float:
        """When the fingers start opening: at the path's end after a grasp judged empty by the
        opening (Retract.EMPTY), over the set-aside spot after the look (Retract.LOOK)."""
        check_retract(retract)
        if retract is Retract.EMPTY:
            return self.judge_time(t0)
        return self.look_end(t0) + self.lift_duration + self.aside_duration + self.place_duration

    def reverse_start(self, t0: float) -> float:
        """When the reversed DMP starts, after a grasp judged empty by the opening."""
        return self.release_time(t0) + self.open_duration

    def retreat_end(self, t0: float, retract: Retract = Retract.EMPTY) -> float:
        """When the tool is back home after a retract (the next attempt's capture)."""
        if retract is Retract.EMPTY:
            return self.reverse_start(t0) + self.tau + self.settle_duration + self.approach_duration
        return self.release_time(t0, retract) + self.open_duration + self.approach_duration


def check_retract(retract) -> None:
    """Raises ValueError unless `retract` is a Retract."""
    if not isinstance(retract, Retract):
        raise ValueError(f"retract must be one of {list(Retract)}; got {retract!r}")
