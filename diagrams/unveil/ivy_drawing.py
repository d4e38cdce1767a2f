"""Drawing the mock-up vine: every random choice of a scene into a `MockupLayout`
(`draw_mockup_layout`; the scene is described in `rgb2dmp.diagrams.unveil.ivy_scene`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.ivy_layout import (
    BACK_X,
    CANE_X,
    CHAIN_SPACING,
    MAX_CHAIN_LEAVES,
    REACH_LIFT,
    REACH_RADIUS,
    STATIC_LEAVES,
    VIEW_Y,
    VIEW_Z,
    WIRE_RGBA,
    CaneLayout,
    IvyLeafLayout,
    LightLayout,
    MockupLayout,
    blade_centre_W,
    blade_origin_W,
    blade_rotation,
    with_springs,
)
from rgb2dmp.diagrams.unveil.ivy_meshes import (
    IVY_SHAPES,
    SHEET_VARIANTS,
    ivy_leaf_outline,
)
from rgb2dmp.diagrams.unveil.vine_config import (
    VineSceneConfig,
    checked_config,
    draw_texture_path,
)
from rgb2dmp.diagrams.unveil.vine_parts import (
    BARK_RGBA,
    RGBA,
    BunchLayout,
    Vec3,
    berries,
    bunch_box,
    bunch_centre_W,
    bunch_layout,
    draw_bunch_berries,
    nearest_to_image_centre,
    vec,
)

# --------------------------------------------------------------------------- drawing


def _draw_frame(rng: np.random.Generator) -> tuple[tuple[float, float], float]:
    """The posts' y (about +-0.30 m: the image edges at the default view) and the top bar's z."""
    left = float(0.30 + rng.uniform(-0.02, 0.02))
    right = float(-0.30 + rng.uniform(-0.02, 0.02))
    return (left, right), float(rng.uniform(1.22, 1.25))


def _polyline(rng, start, end, n: int, wobble: float, x: float) -> tuple[Vec3, ...]:
    """``n`` points from (y, z) ``start`` to ``end`` at depth ``x`` with +-``wobble`` (m)."""
    t = np.linspace(0.0, 1.0, n)
    y = start[0] + t * (end[0] - start[0])
    z = start[1] + t * (end[1] - start[1]) + rng.uniform(-wobble, wobble, n)
    return tuple(vec((x, yi, zi)) for yi, zi in zip(y, z, strict=True))


def _bark(rng: np.random.Generator) -> RGBA:
    s = float(rng.uniform(-0.06, 0.06))
    return (BARK_RGBA[0] + s, BARK_RGBA[1] + s, BARK_RGBA[2] + 0.5 * s, 1.0)


def _draw_main_cane(rng: np.random.Generator) -> CaneLayout:
    """The cane the bunches hang from: across the view at z 1.10-1.16 m, a little sloped."""
    z0, slope = float(rng.uniform(1.10, 1.16)), float(rng.uniform(-0.06, 0.06))
    points = _polyline(rng, (0.45, z0 + slope), (-0.45, z0 - slope), 9, 0.01, CANE_X)
    return CaneLayout(points, float(rng.uniform(0.006, 0.010)), _bark(rng))


def _draw_back_canes(rng: np.random.Generator) -> tuple[CaneLayout, ...]:
    """A low cane, 2-4 diagonal canes, 4-8 twigs and 1-2 wires, all behind the stems."""
    canes = []
    z_low = float(rng.uniform(0.80, 0.88))
    x = float(rng.uniform(*BACK_X))
    canes.append(
        CaneLayout(
            _polyline(rng, (0.45, z_low), (-0.45, z_low + rng.uniform(-0.05, 0.05)), 9, 0.012, x),
            float(rng.uniform(0.006, 0.010)),
            _bark(rng),
        )
    )
    for _ in range(int(rng.integers(2, 5))):
        y0 = float(rng.uniform(-0.35, 0.35))
        y1 = float(np.clip(y0 + rng.choice([-1, 1]) * rng.uniform(0.2, 0.5), -0.45, 0.45))
        start, end = (y0, rng.uniform(0.68, 0.80)), (y1, rng.uniform(1.18, 1.32))
        x = float(rng.uniform(*BACK_X))
        canes.append(
            CaneLayout(
                _polyline(rng, start, end, 7, 0.01, x), float(rng.uniform(0.004, 0.008)), _bark(rng)
            )
        )
    for _ in range(int(rng.integers(4, 9))):
        y0, z0 = float(rng.uniform(-0.35, 0.35)), float(rng.uniform(0.75, 1.25))
        angle = float(rng.uniform(0.0, 2 * math.pi))
        reach = float(rng.uniform(0.08, 0.2))
        end = (y0 + reach * math.cos(angle), z0 + reach * math.sin(angle))
        x = float(rng.uniform(*BACK_X))
        canes.append(CaneLayout(_polyline(rng, (y0, z0), end, 3, 0.004, x), 0.002, _bark(rng)))
    for _ in range(int(rng.integers(1, 3))):
        z = float(rng.uniform(0.9, 1.25))
        x = float(rng.uniform(*BACK_X))
        points = _polyline(rng, (0.45, z), (-0.45, z + rng.uniform(-0.08, 0.08)), 2, 0.0, x)
        canes.append(CaneLayout(points, 0.0012, WIRE_RGBA))
    return tuple(canes)


def _sample_bunch_ys(rng: np.random.Generator, n: int) -> list[float]:
    """The target's bunch near the view centre, others >= 0.14 m apart within the posts."""
    ys = [float(rng.uniform(-0.06, 0.06))]
    for _ in range(200):
        if len(ys) >= n:
            break
        y = float(rng.uniform(-0.26, 0.26))
        if all(abs(y - other) >= 0.14 for other in ys):
            ys.append(y)
    return ys


def _berry_rgba(rng: np.random.Generator, pale: bool) -> RGBA:
    """Pale green (as the mock-up's) or dark purple grapes, a little varied."""
    s = float(rng.uniform(-0.05, 0.05))
    if pale:
        return (0.78 + s, 0.84 + s, 0.58 + 1.5 * s, 1.0)
    return (0.22 + s, 0.08, 0.24 + s, 1.0)


def _draw_bunch(
    rng: np.random.Generator, cane: CaneLayout, y: float, config: VineSceneConfig
) -> BunchLayout:
    """A stem from the cane at ``y`` and its bunch, pale or dark, with a wing 40 % of the time."""
    pale = bool(rng.random() < 0.7)
    stem_length = float(rng.uniform(*config.stem_length))
    lean = float(rng.uniform(-0.15, 0.15))
    top = np.array([0.0, y, cane.z_at(y) - 0.5 * cane.radius])
    bottom = top + stem_length * np.array([0.0, math.sin(lean), -math.cos(lean)])
    length, width, centres, radii = draw_bunch_berries(rng, config)
    if rng.random() < 0.4:
        side = float(rng.choice([-1.0, 1.0]))
        wing_c, wing_r = berries(rng, 0.45 * length, 0.5 * width, sum(config.berry_radius) / 2, 0.0)
        offset = np.array([0.0, side * 0.45 * width, -0.12 * length])
        keep = [
            i
            for i, c in enumerate(wing_c + offset)
            if np.all(np.linalg.norm(centres - c, axis=1) >= 0.85 * (radii + wing_r[i]))
        ]
        centres = np.vstack([centres, wing_c[keep] + offset])
        radii = np.concatenate([radii, wing_r[keep]])
    rgba = [_berry_rgba(rng, pale) for _ in radii]
    return bunch_layout(top, bottom, stem_length, config.stem_radius, length, centres, radii, rgba)


def _reach_centre(bunch: BunchLayout) -> np.ndarray:
    """The reach disc's centre: the target stem's bottom raised REACH_LIFT (m, world)."""
    return np.asarray(bunch.stem_bottom_W) + np.array([0.0, 0.0, REACH_LIFT])


def _in_reach(leaf: IvyLeafLayout, centre_W: np.ndarray) -> bool:
    """Whether any of the blade may lie within REACH_RADIUS of ``centre_W`` in the y-z plane."""
    d = (blade_centre_W(leaf) - centre_W)[1:]
    return float(np.linalg.norm(d)) < REACH_RADIUS + 0.6 * leaf.length


def _draw_leaf(
    rng: np.random.Generator,
    attach_yz: tuple[float, float],
    x: float,
    stalk_from_W,
    length: float,
    hang: float,
    occludes: int,
    static: bool,
    petiole: tuple[float, float] = (0.15, 0.35),
) -> IvyLeafLayout:
    """One leaf of a random shape at depth ``x``, its petiole ``petiole`` (a range) times its
    length; a leaf of ``base`` gets a random pitch."""
    return IvyLeafLayout(
        shape=int(rng.integers(IVY_SHAPES)),
        attach_W=(float(x), float(attach_yz[0]), float(attach_yz[1])),
        length=float(length),
        petiole_length=float(rng.uniform(*petiole) * length),
        hang=float(hang),
        twist=float(rng.uniform(-0.6, 0.6) if static else rng.uniform(-0.25, 0.25)),
        pitch=float(rng.uniform(-0.35, 0.35) if static else 0.0),
        chain=not static,
        stalk_from_W=vec(stalk_from_W),
        occludes=int(occludes),
    )


OCCLUDER_LENGTH = (0.06, 0.17)
"""Range (m) an occluder's blade length is kept in; within it the length is set by the cover."""


def _draw_occluders(rng, cane, bunches, target_index) -> list[IvyLeafLayout]:
    """Two to four leaves hung over the target stem, one or two over each other bunch's, from
    one twig 3-7 cm above the cane (+-8 mm, +-10 mm beside the stem, hanging within 0.2 rad
    of straight down); each as long as it takes for its lowest point to reach 1.5-3 cm below
    its stem's bottom (within OCCLUDER_LENGTH), so the blades' broad part covers the stem and a
    finger at the bunch's top starts on their tips."""
    leaves = []
    for i, bunch in enumerate(bunches):
        count = int(rng.integers(2, 5)) if i == target_index else int(rng.integers(1, 3))
        twig = float(rng.uniform(0.03, 0.07))
        for _ in range(count):
            y = float(bunch.stem_top_W[1] + rng.uniform(-0.01, 0.01))
            z = float(cane.z_at(y) + twig + rng.uniform(-0.008, 0.008))
            hang = float(rng.uniform(-0.2, 0.2))
            unit = _draw_leaf(
                rng, (0.0, 0.0), 0.0, (0, 0, 0), 1.0, hang, i, static=False, petiole=(0.08, 0.18)
            )
            reach = -float(blade_outline_W(unit)[:, 1].min())
            bottom = float(bunch.stem_bottom_W[2] - rng.uniform(0.015, 0.03))
            length = float(np.clip((z - bottom) / reach, *OCCLUDER_LENGTH))
            leaves.append(
                dataclasses.replace(
                    unit,
                    attach_W=(0.0, y, z),
                    stalk_from_W=(CANE_X, y, cane.z_at(y)),
                    length=length,
                    petiole_length=unit.petiole_length * length,
                )
            )
    return leaves


def _outline_points_W(leaf: IvyLeafLayout) -> np.ndarray:
    """The blade's outline at rest (m, world), shape (n, 3)."""
    outline = ivy_leaf_outline(leaf.shape) * leaf.length
    points_B = np.column_stack([np.zeros(len(outline)), outline])
    return blade_origin_W(leaf) + (blade_rotation(leaf).matrix() @ points_B.T).T


def blade_outline_W(leaf: IvyLeafLayout) -> np.ndarray:
    """The blade's outline at rest in the world's y-z plane (m), shape (n, 2)."""
    return _outline_points_W(leaf)[:, 1:]


def _behind_stems(leaf: IvyLeafLayout) -> IvyLeafLayout:
    """The leaf moved back along x until no point of its outline (twisted and pitched as it
    is) comes nearer the camera than BACK_X[0], behind the stems and the bunches' middle."""
    gap = BACK_X[0] - float(_outline_points_W(leaf)[:, 0].min())
    if gap <= 0.0:
        return leaf
    x, y, z = leaf.attach_W
    return dataclasses.replace(leaf, attach_W=(x + gap, y, z))


def _inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Which of ``points`` (n, 2) lie inside ``polygon`` (m, 2) (even-odd rule)."""
    inside = np.zeros(len(points), dtype=bool)
    a, b = polygon, np.roll(polygon, -1, axis=0)
    for (ay, az), (by, bz) in zip(a, b, strict=True):
        crosses = (az > points[:, 1]) != (bz > points[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            y_cross = ay + (points[:, 1] - az) * (by - ay) / (bz - az)
        inside ^= crosses & (points[:, 0] < y_cross)
    return inside


def covers_stem(leaf: IvyLeafLayout, bunch: BunchLayout, margin: float = 0.01) -> bool:
    """Whether the blade at rest covers any of the stem or the 2 cm below it (where a sweep
    starts), widened by ``margin`` (m) each side, seen along x."""
    top = np.asarray(bunch.stem_top_W)[1:]
    bottom = np.asarray(bunch.stem_bottom_W)[1:] - [0.0, 0.02]
    t = np.linspace(0.0, 1.0, 12)[:, None]
    line = top + t * (bottom - top)
    points = np.vstack([line + [dy, 0.0] for dy in (-margin, 0.0, margin)])
    return bool(_inside(points, blade_outline_W(leaf)).any())


def _draw_neighbours(rng, cane, target: BunchLayout, config) -> list[IvyLeafLayout]:
    """Four to eight leaves near the target stem, on the cane beside it or on twigs above,
    none covering the stem (those over it are the occluders'): a draw that would is drawn
    again, up to five times, then left out."""
    leaves = []
    y_t = target.stem_top_W[1]
    for _ in range(int(rng.integers(4, 9))):
        for _ in range(5):
            y = float(y_t + rng.choice([-1, 1]) * rng.uniform(0.03, 0.15))
            z = float(cane.z_at(y) + (rng.uniform(0.03, 0.09) if rng.random() < 0.4 else 0.005))
            length = float(rng.uniform(0.06, config.leaf_length[1]))
            hang = float(rng.uniform(-1.0, 1.0))
            support = (CANE_X, y, cane.z_at(y))
            leaf = _draw_leaf(rng, (y, z), 0.0, support, length, hang, -1, static=False)
            if not covers_stem(leaf, target):
                leaves.append(leaf)
                break
    return leaves


def _over_bunch(leaf: IvyLeafLayout, bunches: tuple[BunchLayout, ...]) -> bool:
    """Whether the blade's centre lies over a bunch's berries (their box in the y-z plane,
    widened by a quarter of the leaf's length)."""
    centre = blade_centre_W(leaf)
    for bunch in bunches:
        box_centre, half = bunch_box(bunch)
        d = np.abs(centre - (np.asarray(bunch.stem_bottom_W) + box_centre))[1:]
        if np.all(d < half[1:] + 0.25 * leaf.length):
            return True
    return False


def _draw_static_leaves(rng, cane, canes, bunches, reach_W) -> list[IvyLeafLayout]:
    """STATIC_LEAVES leaves of ``base`` on the canes and wires over the whole frame, half of
    them in front of the stems; one whose blade may enter the reach disc, or that would hang
    over a bunch's berries, goes behind them."""
    supports = (cane, *canes)
    leaves = []
    for _ in range(int(rng.integers(STATIC_LEAVES[0], STATIC_LEAVES[1] + 1))):
        support = supports[int(rng.integers(len(supports)))]
        points = np.asarray(support.points_W)
        j = int(rng.integers(len(points) - 1))
        p = points[j] + rng.uniform(0.0, 1.0) * (points[j + 1] - points[j])
        if abs(p[1]) > VIEW_Y or not VIEW_Z[0] <= p[2] <= VIEW_Z[1]:
            p[1] = float(rng.uniform(-VIEW_Y, VIEW_Y))
            p[2] = float(support.z_at(p[1])) if support is cane else float(rng.uniform(*VIEW_Z))
        length = float(rng.uniform(0.06, 0.15))
        hang = float(rng.uniform(-1.6, 1.6))
        front = rng.random() < 0.5
        x = float(rng.uniform(-0.035, -0.012)) if front else float(rng.uniform(*BACK_X))
        leaf = _draw_leaf(rng, (p[1], p[2]), x, p, length, hang, -1, static=True)
        if x < BACK_X[0] and (_in_reach(leaf, reach_W) or _over_bunch(leaf, bunches)):
            leaf = dataclasses.replace(leaf, attach_W=(float(rng.uniform(*BACK_X)), p[1], p[2]))
        leaves.append(_behind_stems(leaf) if leaf.attach_W[0] >= BACK_X[0] else leaf)
    return leaves


def _place_chains(rng, chains, target_index, reach_W, config) -> tuple[list, list]:
    """The target's occluders and the leaves in reach (at most MAX_CHAIN_LEAVES, in that order)
    on chains at distinct depths CHAIN_SPACING apart about the task plane, the occluders
    nearest it, springs set; the others become leaves of ``base``: other bunches' occluders
    in front of the stems, the rest behind them."""
    kept, moved = [], []
    for leaf in chains:
        wanted = leaf.occludes == target_index or _in_reach(leaf, reach_W)
        if wanted and len(kept) < MAX_CHAIN_LEAVES:
            kept.append(leaf)
        else:
            x = float(rng.uniform(*BACK_X)) if leaf.occludes < 0 else -0.02
            leaf = dataclasses.replace(leaf, chain=False, attach_W=(x, *leaf.attach_W[1:]))
            moved.append(_behind_stems(leaf) if x >= BACK_X[0] else leaf)
    n = len(kept)
    offsets = (np.arange(n) - (n - 1) / 2) * CHAIN_SPACING
    offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
    n_occluders = sum(leaf.occludes == target_index for leaf in kept)
    order = np.concatenate(
        [rng.permutation(n_occluders), n_occluders + rng.permutation(n - n_occluders)]
    )
    stiffness = rng.uniform(*config.leaf_stiffness, size=n)
    placed = [
        with_springs(
            dataclasses.replace(
                leaf, attach_W=(config.task_plane_x + float(offsets[slot]), *leaf.attach_W[1:])
            ),
            float(k),
            config,
        )
        for leaf, slot, k in zip(kept, order, stiffness, strict=True)
    ]
    return placed, moved


def _draw_lights(rng: np.random.Generator) -> tuple[LightLayout, ...]:
    """A camera headlight (0.45-0.7) and a world key light from the front, above and a side
    (0.35-0.65, so the sheet's folds and the leaves' bends shade), tinted a little warm or
    cool."""
    tint = float(rng.uniform(-0.06, 0.06))
    rgb = (1.0, 1.0 - 0.3 * abs(tint), 1.0 - abs(tint)) if tint > 0 else (1.0 + tint, 1.0, 1.0)
    head = LightLayout("camera", (0.0, 0.0, 1.0), float(rng.uniform(0.45, 0.7)), vec(rgb))
    side = float(rng.choice([-1.0, 1.0]))
    d = np.array([rng.uniform(0.4, 0.8), side * rng.uniform(0.4, 0.9), -rng.uniform(0.1, 0.6)])
    key = LightLayout(
        "world", vec(d / np.linalg.norm(d)), float(rng.uniform(0.35, 0.65)), (1, 1, 1)
    )
    return head, key


def draw_mockup_layout(seed: int, config: VineSceneConfig | None = None) -> MockupLayout:
    """Draws the mock-up vine of ``seed``: every random choice of the scene is made here.

    The draws come from ``numpy.random.default_rng(seed)`` in this order: the background
    texture (`scene.draw_texture_path`), the sheet, the frame, the canes, the bunches, the
    leaves over the stems, the target's neighbours, the leaves of ``base``, their chain
    placement and springs, the lights. Uses the config's bunch, berry, stem, leaf-length,
    leaf physics and task-plane fields; its leaf counts are this module's.

    Raises:
        ValueError: a bad seed or config field (the message names it).
    """
    seed = sdf_text.check_seed(seed)
    config = checked_config(config)
    rng = np.random.default_rng(seed)
    texture = draw_texture_path(rng, seed, config)
    sheet_variant = int(rng.integers(SHEET_VARIANTS))
    post_ys, top_bar_z = _draw_frame(rng)
    cane = _draw_main_cane(rng)
    canes = _draw_back_canes(rng)
    lo, hi = config.num_bunches
    ys = _sample_bunch_ys(rng, int(rng.integers(lo, hi + 1)))
    bunches = tuple(_draw_bunch(rng, cane, y, config) for y in ys)
    target_index = nearest_to_image_centre([bunch_centre_W(b) for b in bunches])
    reach_W = _reach_centre(bunches[target_index])
    chains = _draw_occluders(rng, cane, bunches, target_index)
    chains += _draw_neighbours(rng, cane, bunches[target_index], config)
    static = _draw_static_leaves(rng, cane, canes, bunches, reach_W)
    placed, moved = _place_chains(rng, chains, target_index, reach_W, config)
    return MockupLayout(
        texture_path=texture,
        sheet_variant=sheet_variant,
        post_ys=post_ys,
        top_bar_z=top_bar_z,
        cane=cane,
        canes=canes,
        bunches=bunches,
        leaves=tuple(placed + moved + static),
        target_index=target_index,
        lights=_draw_lights(rng),
    )
