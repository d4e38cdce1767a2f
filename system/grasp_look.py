"""The robot's look after a lift: did the target move with the hand?

After a grasp the fingers' opening cannot tell the target from a neighbour closed on instead
(their openings overlap for every kind), so the robot looks: it takes an image with the lifted
hand, carries the hand sideways in the table plane, takes a second image and compares where the
target's mask lies in the two. A held target moves with the hand by about the hand's own image
shift (the projection of the tool's displacement, from the arm's kinematics and the camera
pose); a target left on the table stays where it was. Numpy only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hand_followed", "mask_centroid"]


def mask_centroid(mask) -> np.ndarray | None:
    """The mean pixel (x, y) of a mask's nonzero pixels, or None for an empty or absent mask.

    Raises:
        ValueError: a mask that is not two-dimensional.
    """
    if mask is None:
        return None
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise ValueError(f"a target mask must be (H, W); got shape {mask.shape}")
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        return None
    return np.array([xs.mean(), ys.mean()])


def hand_followed(mask_before, mask_after, hand_shift_px) -> float | None:
    """How far the target's mask moved along the hand's image shift, as a share of it (about 1
    for a held target, about 0 for one left on the table), or None when the look cannot tell:
    the mask absent from either image, or a hand shift under 1 px.

    Args:
        mask_before, mask_after: the target's masks (H, W), nonzero = target, or None when the
            target was not found in that image.
        hand_shift_px: the hand's displacement between the two images, in pixels (x, y).

    Raises:
        ValueError: a hand shift that is not 2 finite numbers, a mask that is not (H, W).
    """
    shift = np.asarray(hand_shift_px, dtype=float)
    if shift.shape != (2,) or not np.all(np.isfinite(shift)):
        raise ValueError(f"hand_shift_px must be 2 finite pixels; got {hand_shift_px!r}")
    before, after = mask_centroid(mask_before), mask_centroid(mask_after)
    length = float(np.linalg.norm(shift))
    if before is None or after is None or length < 1.0:
        return None
    return float((after - before) @ shift) / length**2
