"""The dense clutter's layout: a target surrounded and touched by everyday objects, piles of two.

World W as for the sparse clutter (`rgb2dmp.diagrams.grasp.scene`): z up, metres, the table top
the plane z = top_z. Every object is a library shape (`everyday_shapes.EverydayShape`, from the
"seen" or the "unseen" families, ``ClutterSceneConfig.shapes``) standing upright with a random
yaw, its bottom 1 mm above what it stands on. Footprints are the shapes' convex polygons, so
that flat sides can meet.

- 10-20 objects (DENSE_NUM_OBJECTS); the target (``object_0``) near the table centre, the only
  object of its kind.
- Neighbours packed around it, each `CONTACT_GAP` (0-4 mm) from the target's footprint: from
  a random direction on, each next one at the first direction past the previous one's where
  it fits (boxes, blocks and books turned to face the target with a side), until at least the
  drawn number (DENSE_NUM_NEIGHBOURS, 4-7) stand there and they cover MIN_SURROUND, 8 at most.
  The first is taller than the target where its shape set has one. A layout is kept only when
  at least MIN_CONTACTS neighbours lie within 4 mm and neighbours lie within SURROUND_REACH of
  the target's outline in at least MIN_SURROUND of the directions from its centre
  (`surround_fraction`).
- 1-2 piles of two (NUM_PILES, where the objects leave room): a box or a book with a block, a
  small book or box, a can or an irregular shape on top, its footprint `PILE_MARGIN` inside
  the base's top (its centre of mass well inside, so it stands).
- The others, the piles' bases among them, scattered over the table, mostly near the target
  (`SCATTER_SPREAD`), `SCATTER_GAP` apart at least.
- Footprints never overlap; neighbours may touch one another.

`draw_dense_layout` makes every random choice (from ``numpy.random.default_rng(seed)``); the
SDF is written from the layout as for the sparse clutter.
"""

from __future__ import annotations

import math

import numpy as np

from rgb2dmp.diagrams.grasp.clutter_layout import (
    DROP,
    ClutterLayout,
    ObjectLayout,
    TableLayout,
    placement_area,
    rounded_pose,
)
from rgb2dmp.diagrams.grasp.everyday_shapes import (
    DENSE_KINDS,
    SCALE_RANGE,
    EverydayShape,
    draw_everyday_shape,
    families_of,
)
from rgb2dmp.diagrams.grasp.object_library import family_model

__all__ = [
    "CONTACT_GAP",
    "DENSE_NUM_NEIGHBOURS",
    "DENSE_NUM_OBJECTS",
    "MIN_CONTACTS",
    "MIN_SURROUND",
    "PILE_MARGIN",
    "SCATTER_GAP",
    "SURROUND_REACH",
    "draw_dense_layout",
    "draw_spare",
    "footprint_gap",
    "pile_pairs",
    "placed_footprint",
    "surround_fraction",
]

DENSE_NUM_OBJECTS = (10, 20)
DENSE_NUM_NEIGHBOURS = (4, 7)
CONTACT_GAP = (0.0, 0.004)
"""(min, max) gap between the target's footprint and a neighbour's as placed (m)."""
MIN_CONTACTS = 4
"""Neighbours within CONTACT_GAP[1] of the target a layout needs."""
SURROUND_REACH = 0.015
"""A direction from the target's centre is covered when a neighbour's footprint starts within
this of the target's outline along it (m): too little room for a finger."""
MIN_SURROUND = 0.6
"""The share of directions a layout's neighbours must cover."""
SCATTER_GAP = 0.003
"""The least gap between the footprints of objects other than a neighbour pair (m)."""
SCATTER_SPREAD = 0.12
"""Two in three spots tried for a scattered object are this far from the target in x and y
(m, standard deviation), the others anywhere on the table."""
NEIGHBOUR_GAP = 0.0005
"""The least gap between two neighbours' footprints (m): they may touch."""
PILE_MARGIN = 0.005
"""A piled object's footprint lies this far inside its base's top (m)."""
NUM_PILES = (1, 2)
_RING_POOL = 8
"""The most neighbours a target gets."""

_PILE_BASES = ("box", "book")
_PILE_TOPS = ("block", "book", "box", "can", "irregular")
_KIND_WEIGHTS = {
    "mug": 2.0,
    "can": 2.0,
    "box": 2.5,
    "ball": 1.5,
    "bottle": 2.0,
    "block": 1.0,
    "book": 1.0,
    "irregular": 1.5,
}
_NEIGHBOUR_WEIGHTS = {**_KIND_WEIGHTS, "book": 0.3, "block": 0.6}
"""Neighbours are rarely flat."""
_FLAT_SIDED = ("box", "block", "book")
_RING_STEP = np.deg2rad(8.0)
_DIRECTIONS = 72
_PLACEMENT_TRIES = 60


def placed_footprint(shape: EverydayShape, x: float, y: float, yaw: float) -> list[np.ndarray]:
    """The shape's footprint polygons in world (x, y) at the pose (x, y, yaw) (m, rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s], [s, c]])
    return [p @ rotation.T + [x, y] for p in shape.footprint]


def _edges(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(edge vectors, outward unit normals) of a counter-clockwise polygon's edges."""
    d = np.vstack([p[1:], p[:1]]) - p
    n = np.stack([d[:, 1], -d[:, 0]], axis=1)
    return d, n / np.sqrt((n * n).sum(1))[:, None]


def _convex_gap(p: np.ndarray, q: np.ndarray) -> float:
    """The distance between two convex polygons, or minus their least overlap along an edge
    normal where they overlap (m)."""
    (dp, np_), (dq, nq) = _edges(p), _edges(q)
    normals = np.vstack([np_, nq])
    a, b = p @ normals.T, q @ normals.T
    separation = np.maximum(b.min(0) - a.max(0), a.min(0) - b.max(0)).max()
    if separation <= 0:
        return float(separation)
    best = np.inf
    for points, start, seg in ((p, q, dq), (q, p, dp)):
        rel = points[:, None, :] - start[None, :, :]
        t = np.clip((rel * seg).sum(-1) / (seg * seg).sum(-1), 0.0, 1.0)
        off = rel - t[..., None] * seg
        best = min(best, float((off * off).sum(-1).min()))
    return float(np.sqrt(best))


def footprint_gap(a: list[np.ndarray], b: list[np.ndarray]) -> float:
    """The gap between two placed footprints (`placed_footprint`): their polygons' least
    distance, negative where they overlap (m)."""
    return min(_convex_gap(p, q) for p in a for q in b)


def _ray_intervals(poly: np.ndarray, centre, directions: np.ndarray):
    """(t_in, t_out) (D,) of the rays centre + t d through a convex polygon; t_in > t_out where
    a ray misses it."""
    _, normals = _edges(poly)
    num = ((poly - centre) * normals).sum(1)[:, None]  # (k, 1)
    den = normals @ directions.T  # (k, D)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    t_in = np.where(den < 0, t, -np.inf).max(0)
    t_out = np.where(den > 0, t, np.inf).min(0)
    parallel_out = np.any((np.abs(den) < 1e-12) & (num < 0), axis=0)
    return t_in, np.where(parallel_out, -np.inf, t_out)


def _surround(target, centre, neighbours, reach: float = SURROUND_REACH) -> float:
    """The share of directions from `centre` in which a footprint of `neighbours` starts
    within `reach` (m) of where the ray leaves the `target` footprint."""
    angles = np.linspace(0.0, 2 * np.pi, _DIRECTIONS, endpoint=False)
    directions = np.stack([np.cos(angles), np.sin(angles)], 1)
    exit_t = np.zeros(_DIRECTIONS)
    for poly in target:
        t_in, t_out = _ray_intervals(poly, centre, directions)
        exit_t = np.where(t_in <= t_out, np.maximum(exit_t, t_out), exit_t)
    covered = np.zeros(_DIRECTIONS, bool)
    for footprint in neighbours:
        for poly in footprint:
            t_in, t_out = _ray_intervals(poly, centre, directions)
            covered |= (t_in <= t_out) & (t_in <= exit_t + reach) & (t_out >= exit_t)
    return float(covered.mean())


def _footprints(layout: ClutterLayout) -> list[list[np.ndarray]]:
    return [placed_footprint(o.shape, o.pose[0], o.pose[1], o.pose[3]) for o in layout.objects]


def _on_table(layout: ClutterLayout) -> list[bool]:
    """Whether each object stands on the table (not on another)."""
    return [o.pose[2] <= layout.table.top_z + DROP + 1e-6 for o in layout.objects]


def surround_fraction(layout: ClutterLayout, reach: float = SURROUND_REACH) -> tuple[float, int]:
    """(the share of directions from the target's centre in which another standing object's
    footprint starts within `reach` (m) of the target's outline, the number of objects within
    CONTACT_GAP[1] of the target's footprint) of a dense layout."""
    footprints, standing = _footprints(layout), _on_table(layout)
    target = footprints[0]
    others = [f for f, s in zip(footprints[1:], standing[1:], strict=True) if s]
    gaps = [footprint_gap(target, f) for f in others]
    contacts = sum(g <= CONTACT_GAP[1] + 1e-6 for g in gaps)
    near = [f for f, g in zip(others, gaps, strict=True) if g <= reach]
    return _surround(target, layout.objects[0].pose[:2], near, reach), contacts


def pile_pairs(layout: ClutterLayout) -> list[tuple[int, int]]:
    """(base, top) object indices of the layout's piles: each object that stands on another."""
    footprints, standing = _footprints(layout), _on_table(layout)
    pairs = []
    for k, obj in enumerate(layout.objects):
        if standing[k]:
            continue
        under = [
            b
            for b, other in enumerate(layout.objects)
            if standing[b]
            and abs(other.pose[2] + other.shape.height + DROP - obj.pose[2]) < 1e-5
            and footprint_gap(footprints[b], footprints[k]) < 0
        ]
        pairs.append((under[0], k))
    return pairs


def _weights(kinds, table) -> np.ndarray:
    w = np.array([table[k] for k in kinds])
    return w / w.sum()


def _draw_kind_shape(rng, kinds, weights, shapes: str) -> EverydayShape:
    kind = kinds[int(rng.choice(len(kinds), p=weights))]
    families = families_of([kind], shapes)
    return draw_everyday_shape(rng, families[int(rng.integers(len(families)))])


def _draw_taller(rng, kinds, height: float, shapes: str) -> EverydayShape | None:
    """A shape of `kinds` taller than `height` (m) by 5 mm, or None where none can be."""
    tall = [
        f
        for f in families_of(kinds, shapes)
        if family_model(f.name).height * SCALE_RANGE[1] > height + 0.005
    ]
    if not tall:
        return None
    for _ in range(20):
        shape = draw_everyday_shape(rng, tall[int(rng.integers(len(tall)))])
        if shape.height > height + 0.005:
            return shape
    return None


def _pile_offset(rng, base: EverydayShape, top: EverydayShape):
    """(dx, dy, relative yaw) of `top` on `base` in the base's frame, its footprint PILE_MARGIN
    inside the base's top, or None where it does not fit."""
    half = np.array(base.dims["size"][:2]) / 2 - PILE_MARGIN
    for _ in range(8):
        yaw = float(rng.choice([0.0, np.pi / 2]) + rng.uniform(-0.25, 0.25))
        points = np.vstack(placed_footprint(top, 0.0, 0.0, yaw))
        room = half - np.abs(points).max(0)
        if np.all(room > 0):
            dx, dy = (float(rng.uniform(-r, r)) for r in room)
            return dx, dy, yaw
    return None


def _draw_piles(rng, kinds, shapes: str, count: int) -> list[tuple]:
    """Up to `count` piles of `kinds`: (base, top, (dx, dy, relative yaw)), each base a box or
    a book, its top the first of five drawn that fits on it (`_pile_offset`)."""
    bases = [k for k in _PILE_BASES if k in kinds]
    tops = [k for k in _PILE_TOPS if k in kinds]
    piles = []
    for _ in range(count if bases else 0):
        base = _draw_kind_shape(rng, bases, _weights(bases, _KIND_WEIGHTS), shapes)
        for _ in range(5):
            top = _draw_kind_shape(rng, tops, _weights(tops, _KIND_WEIGHTS), shapes)
            fit = _pile_offset(rng, base, top)
            if fit is not None:
                piles.append((base, top, fit))
                break
    return piles


def _inside(footprint: list[np.ndarray], x_lim, y_lim) -> bool:
    points = np.vstack(footprint)
    return bool(
        points[:, 0].min() >= x_lim[0]
        and points[:, 0].max() <= x_lim[1]
        and points[:, 1].min() >= y_lim[0]
        and points[:, 1].max() <= y_lim[1]
    )


def _ring_distance(target, shape, centre, direction, yaw: float, gap: float) -> float | None:
    """The distance along `direction` from `centre` at which `shape` (at `yaw`) stands `gap`
    from the target's footprint (bisection), or None."""
    # Where the two bounding circles stand `gap` apart, the footprints do too.
    lo = 0.0
    hi = shape.footprint_radius + np.linalg.norm(np.vstack(target) - centre, axis=1).max() + gap
    at_origin = placed_footprint(shape, 0.0, 0.0, yaw)

    def gap_at(d):
        offset = centre + d * direction
        return footprint_gap(target, [p + offset for p in at_origin])

    while hi - lo > 2e-5:
        mid = 0.5 * (lo + hi)
        if gap_at(mid) < gap:
            lo = mid
        else:
            hi = mid
    return hi if abs(gap_at(hi) - gap) < 3e-4 else None


class _Table:
    """The footprints placed so far, with their centres and radii for a quick first test."""

    def __init__(self, x_lim, y_lim):
        self.x_lim, self.y_lim = x_lim, y_lim
        self.items: dict[int, tuple[np.ndarray, float, list[np.ndarray]]] = {}

    def clear(self, footprint, xy, radius: float, gap: float, skip=()) -> bool:
        """Whether `footprint` lies in the area and at least `gap` from every placed one but
        those of `skip`."""
        if not _inside(footprint, self.x_lim, self.y_lim):
            return False
        for k, (centre, r, other) in self.items.items():
            if k in skip or np.hypot(*(xy - centre)) - radius - r >= gap:
                continue
            if footprint_gap(footprint, other) < gap:
                return False
        return True


def _place(rng, shapes, n_near, n_pool, piles, cx, x_lim, y_lim) -> dict | None:
    """{index: (x, y, yaw)} of every object standing on the table, or None: objects 1 to
    `n_pool` are the neighbours' candidates, packed around the target in turn until `n_near`
    of them stand there and they cover MIN_SURROUND."""
    table = _Table(x_lim, y_lim)
    centre = np.array([cx + rng.uniform(-0.05, 0.05), rng.uniform(-0.08, 0.08)])
    yaw0 = float(rng.uniform(-np.pi, np.pi))
    placed = {0: (*centre, yaw0)}
    target = placed_footprint(shapes[0], *centre, yaw0)
    table.items[0] = (centre, shapes[0].footprint_radius, target)
    # The neighbours packed around the target: each at the first free direction after the
    # previous one's, in steps of _RING_STEP, facing it with a side where it has flat ones.
    first = angle = float(rng.uniform(0, 2 * np.pi))
    near = []
    for k in range(1, n_pool + 1):
        if len(near) >= n_near and _surround(target, centre, near) >= MIN_SURROUND:
            break
        radius = shapes[k].footprint_radius
        yaw_offset = float(rng.choice([0.0, np.pi / 2]) + rng.uniform(-0.2, 0.2))
        if shapes[k].kind not in _FLAT_SIDED:
            yaw_offset = float(rng.uniform(-np.pi, np.pi))
        gap = float(rng.uniform(*CONTACT_GAP))
        last = angle  # a candidate that fits nowhere leaves the next to start here
        while angle < first + 2 * np.pi - _RING_STEP / 2:
            direction = np.array([np.cos(angle), np.sin(angle)])
            yaw = float(math.remainder(angle + yaw_offset, 2 * math.pi))
            d = _ring_distance(target, shapes[k], centre, direction, yaw, gap)
            if d is not None:
                xy = centre + d * direction
                footprint = placed_footprint(shapes[k], *xy, yaw)
                if table.clear(footprint, xy, radius, NEIGHBOUR_GAP, skip=(0,)):
                    placed[k] = (*xy, yaw)
                    table.items[k] = (xy, radius, footprint)
                    near.append(footprint)
                    break
            angle += _RING_STEP
        else:
            angle = last
    contacts = sum(footprint_gap(target, f) <= CONTACT_GAP[1] + 1e-6 for f in near)
    if 1 not in placed or contacts < MIN_CONTACTS or _surround(target, centre, near) < MIN_SURROUND:
        return None
    # A neighbour that found no spot by the target joins the others.
    rest = [k for k in range(1, len(shapes)) if k not in placed and k not in piles]
    rest.sort(key=lambda k: -shapes[k].footprint_radius)
    for k in rest:
        radius = shapes[k].footprint_radius
        for attempt in range(300):
            if attempt % 3:  # two tries in three near the target, in the camera's view
                xy = centre + rng.normal(0.0, SCATTER_SPREAD, 2)
            else:
                xy = np.array([rng.uniform(*x_lim), rng.uniform(*y_lim)])
            yaw = float(rng.uniform(-np.pi, np.pi))
            footprint = placed_footprint(shapes[k], *xy, yaw)
            if table.clear(footprint, xy, radius, SCATTER_GAP):
                placed[k] = (*xy, yaw)
                table.items[k] = (xy, radius, footprint)
                break
        else:
            return None
    return placed


def draw_dense_layout(seed: int, config) -> ClutterLayout:
    """Draws the dense table of `seed` (see the module docstring).

    The draws, in order: the number of objects, the target's kind (unless the config names
    it), the target's shape, the number of neighbours, the neighbour candidates' shapes (the
    first a taller one), the piles, the other objects' shapes, then whole placements until
    one keeps the rules (at most 60 tries).

    Args:
        seed: A non-negative integer.
        config: A validated `scene.ClutterSceneConfig` with ``clutter == "dense"``: its target
            kind(s), shape set and table are used.

    Raises:
        ValueError: no placement kept the rules (the message names the seed).
    """
    rng = np.random.default_rng(seed)
    top_z, cx = float(config.table_top_z), float(config.table_centre_x)
    n = int(rng.integers(DENSE_NUM_OBJECTS[0], DENSE_NUM_OBJECTS[1] + 1))
    if config.target_kind is not None:
        target_kind = config.target_kind
    else:
        target_kind = config.target_kinds[int(rng.integers(len(config.target_kinds)))]
    others = [k for k in DENSE_KINDS if k != target_kind]
    target_families = families_of([target_kind], config.shapes)
    shapes = [draw_everyday_shape(rng, target_families[int(rng.integers(len(target_families)))])]
    n_near = int(rng.integers(DENSE_NUM_NEIGHBOURS[0], DENSE_NUM_NEIGHBOURS[1] + 1))
    taller = _draw_taller(rng, others, shapes[0].height, config.shapes)
    if taller is not None:
        shapes.append(taller)
    near_w, rest_w = _weights(others, _NEIGHBOUR_WEIGHTS), _weights(others, _KIND_WEIGHTS)
    n_pool = min(_RING_POOL, n - 1)
    while len(shapes) < n_pool + 1:
        shapes.append(_draw_kind_shape(rng, others, near_w, config.shapes))
    count = min(int(rng.integers(NUM_PILES[0], NUM_PILES[1] + 1)), (n - n_pool - 1) // 2)
    piles = {}  # top index: (base index, dx, dy, relative yaw)
    for base, top, fit in _draw_piles(rng, others, config.shapes, count):
        piles[len(shapes) + 1] = (len(shapes), *fit)
        shapes += [base, top]
    while len(shapes) < n:
        shapes.append(_draw_kind_shape(rng, others, rest_w, config.shapes))
    x_lim, y_lim = placement_area(cx)
    for _ in range(_PLACEMENT_TRIES):
        placed = _place(rng, shapes, n_near, n_pool, piles, cx, x_lim, y_lim)
        if placed is not None:
            break
    else:
        raise ValueError(f"config: could not place the dense clutter of seed {seed} on the table")
    poses = {}
    for k, (x, y, yaw) in placed.items():
        poses[k] = rounded_pose(x, y, top_z + DROP, yaw)
    for t, (b, dx, dy, yaw) in piles.items():
        bx, by, bz, byaw = poses[b]
        c, s = math.cos(byaw), math.sin(byaw)
        poses[t] = rounded_pose(
            bx + c * dx - s * dy,
            by + s * dx + c * dy,
            bz + shapes[b].height + DROP,
            math.remainder(byaw + yaw, 2 * math.pi),
        )
    objects = tuple(ObjectLayout(f"object_{k}", shapes[k], poses[k]) for k in range(n))
    return ClutterLayout(TableLayout(cx, top_z), objects)


def draw_spare(rng: np.random.Generator, target_kind: str, shapes: str) -> EverydayShape:
    """A spare object for a dense scene's variants: a kind other than the target's (as the
    scattered objects are drawn) from shape set `shapes`."""
    others = [k for k in DENSE_KINDS if k != target_kind]
    return _draw_kind_shape(rng, others, _weights(others, _KIND_WEIGHTS), shapes)
