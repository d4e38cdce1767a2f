"""The robot's look after a lift: did the target move with the hand?

After a grasp the fingers' opening cannot tell the target from a neighbour closed on instead
(their openings overlap for every kind), so the robot looks: it takes an image with the lifted
hand, carries the hand sideways in the table plane, takes a second image and compares where the
target's mask lies in the two. A held target moves with the hand by about the hand's own image
shift (the projection of the tool's displacement, from the arm's kinematics and the camera
pose); a target left on the table stays where it was. A hand seen holding something else sets
it aside (`set_aside_spot`: a free place on the table, from the same image) before the next
attempt, so that the next image shows the target without it. Numpy only.
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.system.pinhole import check_pose, project_world_to_pixel

__all__ = ["hand_followed", "look_verdict", "mask_centroid", "set_aside_spot"]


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


def look_verdict(
    followed,
    fraction: float,
    seen_at_hand_xy,
    seen_on_table_xy,
    hand_xy,
    closed_xy,
    *,
    away: float = 0.06,
    near: float = 0.15,
) -> bool | None:
    """The look's verdict: True (the hand holds the target), False (it was left behind) or None
    (the look cannot tell; the finger opening's judgement stands).

    Held: the mask followed at least `fraction` of the hand's image shift (`hand_followed`).
    Left behind: otherwise, the target's mask in the second image is more than `away` from the
    pads where they are now (its centroid's ray met at the pads' height) and within `near` of
    where they closed (the ray met on the table): a mask elsewhere is another object taken for
    the target, or the target pushed off, and tells nothing.

    Args:
        followed: `hand_followed`'s share, or None.
        fraction: the share for "held".
        seen_at_hand_xy, seen_on_table_xy: where the ray through the target mask's centroid in
            the second image meets the horizontal plane of the pads, and the table (m, xy); None
            for no mask.
        hand_xy, closed_xy: the pads' centre now and when the fingers closed (m, xy).
    """
    if followed is not None and followed >= fraction:
        return True
    if seen_at_hand_xy is None or seen_on_table_xy is None:
        return None
    at_hand = np.asarray(seen_at_hand_xy, dtype=float) - np.asarray(hand_xy, dtype=float)
    on_table = np.asarray(seen_on_table_xy, dtype=float) - np.asarray(closed_xy, dtype=float)
    left = np.linalg.norm(at_hand) > away and np.linalg.norm(on_table) <= near
    return False if left else None


def _free_discs(occupied: np.ndarray, px: np.ndarray, radius: np.ndarray, block: int = 4):
    """Whether the disc of `radius` (pixels) about each pixel `px` (N, 2) lies inside the image
    and holds no occupied pixel. The occupancy is taken in blocks of `block` pixels (a block
    with any occupied pixel is occupied; a disc must clear its corners)."""
    h, w = occupied.shape
    hb, wb = -(-h // block), -(-w // block)
    padded = np.zeros((hb * block, wb * block), bool)
    padded[:h, :w] = occupied
    taken = padded.reshape(hb, block, wb, block).any(axis=(1, 3))
    rows, cols = np.nonzero(taken)
    centres = (np.column_stack([cols, rows]) + 0.5) * block
    border = np.minimum.reduce([px[:, 0], px[:, 1], w - px[:, 0], h - px[:, 1]])
    free = border >= radius
    if len(centres):
        nearest = np.full(len(px), np.inf)
        for start in range(0, len(px), 256):  # bounded memory: 256 candidates at a time
            d = np.linalg.norm(px[start : start + 256, None, :] - centres[None], axis=2)
            nearest[start : start + 256] = d.min(axis=1)
        free &= nearest - block / np.sqrt(2.0) >= radius
    return free


def set_aside_spot(
    occupied,
    intrinsics,
    X_WC,
    table_z: float,
    area_xy,
    target_xy,
    hand_xy,
    base_xy,
    *,
    clearance: float = 0.05,
    keep_away: float = 0.18,
    reach=(0.35, 0.80),
    corridor_deg: float = 45.0,
    spacing: float = 0.02,
) -> np.ndarray | None:
    """Where to put down an object the hand holds instead of the target (m, world xy).

    The spot is a point of the table top whose disc of radius `clearance` is free in the image
    (no occupied pixel, wholly in view), at least `keep_away` from the target, within
    `reach` of the arm's base and, where any such spot exists, outside the sector of half-angle
    `corridor_deg` from the target towards the base (where the next approach comes from);
    of those, the nearest to the hand.

    Args:
        occupied: bool (H, W), pixels that show an object or the robot (not free table).
        intrinsics: (fx, fy, cx, cy) in pixels.
        X_WC: the camera's pose (RigidTransform or 4x4) when the image was taken.
        table_z: height of the table top (m).
        area_xy: ((x_min, x_max), (y_min, y_max)) of the table top objects may stand on (m).
        target_xy, hand_xy, base_xy: the target's, the hand's and the arm base's xy (m).
        clearance, keep_away, reach (min, max), corridor_deg, spacing: the rules above (m,
            degrees); `spacing` is that of the candidates' grid.

    Returns:
        The spot's (x, y), or None when no point of the table qualifies.

    Raises:
        ValueError: an occupancy that is not (H, W), or a point that is not 2 finite numbers.
    """
    occupied = np.asarray(occupied, dtype=bool)
    if occupied.ndim != 2:
        raise ValueError(f"occupied must be (H, W); got shape {occupied.shape}")
    points = {}
    for name, value in (("target_xy", target_xy), ("hand_xy", hand_xy), ("base_xy", base_xy)):
        v = np.asarray(value, dtype=float)
        if v.shape != (2,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be 2 finite numbers (m); got {value!r}")
        points[name] = v
    (x_min, x_max), (y_min, y_max) = area_xy
    xs = np.arange(x_min + clearance, x_max - clearance + 1e-9, spacing)
    ys = np.arange(y_min + clearance, y_max - clearance + 1e-9, spacing)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    if len(grid) == 0:
        return None
    to_base = np.linalg.norm(grid - points["base_xy"], axis=1)
    away = grid - points["target_xy"]
    keep = (to_base >= reach[0]) & (to_base <= reach[1])
    keep &= np.linalg.norm(away, axis=1) >= keep_away
    grid, away = grid[keep], away[keep]
    if len(grid) == 0:
        return None
    p_W = np.column_stack([grid, np.full(len(grid), float(table_z))])
    fx, fy, cx, cy = intrinsics
    px = project_world_to_pixel(p_W, fx, fy, cx, cy, X_WC)
    # The clearance in pixels at each point's depth (the larger focal length: conservative).
    R_WC, p_WC = check_pose(X_WC)
    depth = (p_W - p_WC) @ R_WC[:, 2]
    free = _free_discs(occupied, px, max(fx, fy) * clearance / depth)
    grid, away = grid[free], away[free]
    if len(grid) == 0:
        return None
    towards = points["base_xy"] - points["target_xy"]
    cos = (away @ towards) / (np.linalg.norm(away, axis=1) * max(np.linalg.norm(towards), 1e-9))
    beside = cos < np.cos(np.deg2rad(corridor_deg))
    if beside.any():
        grid = grid[beside]
    return grid[np.argmin(np.linalg.norm(grid - points["hand_xy"], axis=1))].copy()
