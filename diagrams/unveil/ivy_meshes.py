"""Ivy leaf meshes and the folded backing sheet of the unveil mock-up, generated from fixed seeds.

The real mock-up is artificial ivy (3-5-lobed leaves of several sizes and shades) hanging in
front of a white sheet with folds. This module draws both with numpy and OpenCV only, from
``numpy.random.default_rng`` streams with fixed seeds, and writes them as textured OBJ meshes
(``v``/``vt``/``vn``, an MTL naming a PNG by its file name) that Drake's ``Mesh`` takes. The
library is committed under ``models/ivy/``; ``python -m rgb2dmp.diagrams.unveil.ivy_meshes
--write`` regenerates it byte for byte.

Leaf frame L (unit length; an SDF scales a leaf by its length with ``<scale>``): the petiole
attaches at the origin, the blade hangs along -z with its tip at z = -1, the heart-shaped base
stays at z <= 0.05, and the upper side faces -x. Shape k (``0 <= k < IVY_SHAPES``) has its own
outline and shade. Each shape has two surfaces, both graphs over (y, z) with the same bend (a
shallow V along the midrib and a curl of the tip away from the viewer):

* the front (upper side, normals towards -x), ``LEAF_SEPARATION / 2`` in front of the mid
  surface;
* the back (underside, normals towards +x, a lighter, greyer green), as far behind it.

Sheet frame S: a cloth ``SHEET_SIZE`` (y, z) centred at the origin, mean plane x = 0, front
facing -x, folded by broad vertical undulations, narrow vertical creases and a few diagonal ones,
up to ``SHEET_FOLD_DEPTH`` deep. All sheet variants share one off-white cloth texture.

Texture coordinates follow OBJ's convention (v = 0 at the bottom row of the image); seen from
the front, the image's right is -y and its top +z.
"""

from __future__ import annotations

import argparse
import functools
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.models import MODELS_DIR
from rgb2dmp.system.errors import InputError

__all__ = [
    "IVY_DIR",
    "IVY_SHAPES",
    "LEAF_SEPARATION",
    "SHEET_FOLD_DEPTH",
    "SHEET_SIZE",
    "SHEET_VARIANTS",
    "ivy_leaf_area",
    "ivy_leaf_centroid",
    "ivy_leaf_meshes",
    "ivy_leaf_outline",
    "ivy_leaf_width",
    "sheet_mesh",
    "write_ivy_library",
]

IVY_DIR = MODELS_DIR / "ivy"
"""Folder of the committed library."""

IVY_SHAPES = 12
"""Number of leaf shapes in the library."""

SHEET_VARIANTS = 4
"""Number of folded sheets in the library."""

LEAF_SEPARATION = 0.0075
"""Distance along x between a leaf's front and back surfaces at unit length: 0.45-1.05 mm for
leaves 6-14 cm long."""

SHEET_SIZE = (1.3, 1.1)
"""(width along y, height along z) of the sheet, metres."""

SHEET_FOLD_DEPTH = 0.02
"""Bound on |x| of the sheet's surface, metres."""

_LOBES = (5, 3, 5, 4, 5, 3, 5, 4, 5, 3, 5, 4)
"""Number of lobes of each shape."""

_TONES = (0.0, 0.55, 0.2, 0.85, 0.4, 1.0, 0.1, 0.65, 0.3, 0.75, 0.5, 0.9)
"""Shade of each shape: 0 dark olive green, 1 mid yellow-olive green."""

_DARK_GREEN = np.array([35.0, 44.0, 15.0])  # HSV 79 deg, 0.66, 0.17
_LIGHT_GREEN = np.array([92.0, 101.0, 42.0])  # HSV 69 deg, 0.58, 0.40
_SHEEN = np.array([168.0, 178.0, 116.0])
_VEIN = np.array([178.0, 186.0, 128.0])
_UNDERSIDE_GREY = np.array([158.0, 168.0, 146.0])
_CLOTH = np.array([238.0, 237.0, 232.0])

_OUTLINE_POINTS = 112
_RINGS = 3  # rings of vertices from the fan centre to the outline: 112 * (2 * 3 - 1) triangles

_LEAF_TEXTURE_PX = 256
_LEAF_TEXTURE_SPAN = 1.25
"""Side of the square the leaf texture covers at unit length: y in [-0.625, 0.625], z in
[-1.1, 0.15]."""
_LEAF_TEXTURE_BOTTOM = -1.1

_SHEET_GRID = (91, 27)  # vertices along y and z: 4680 triangles, 14 mm apart across creases
_SHEET_TEXTURE_SIZE = (432, 512)  # (height, width) px, the sheet's aspect


def _check_index(value, name: str, count: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= value < count:
        raise InputError(f"{name}: expected an integer in [0, {count}), got {value!r}")
    return int(value)


# --------------------------------------------------------------------------- leaf outlines


@dataclass(frozen=True)
class _LeafDesign:
    """Every drawn choice of one leaf shape, at unit length.

    Attributes:
        outline: (y, z) of the outline, array shape (_OUTLINE_POINTS, 2), counter-clockwise in
            the (y, z) plane.
        tips: (y, z) of the lobe tips, array shape (lobes, 2), the terminal tip first.
        fan_centre: (y, z) of a point the outline is star-shaped about: the triangles' centre.
        tone: shade in [0, 1] (0 dark olive green, 1 mid yellow-olive green).
        fold: slope of the V along the midrib (x per unit |y|).
        curl: x of the tip's curl away from the viewer at z = -1.
        twist: x per unit y * (-z).
        seed: seed of the texture's random details.
    """

    outline: np.ndarray
    tips: np.ndarray
    fan_centre: np.ndarray
    tone: float
    fold: float
    curl: float
    twist: float
    seed: int


def _polar(angle: float, radius: float) -> np.ndarray:
    """(y, z) of the point `radius` from the origin, `angle` rad from -z towards +y."""
    return np.array([radius * np.sin(angle), -radius * np.cos(angle)])


def _bulged_edge(a: np.ndarray, b: np.ndarray, bulge: float, count: int) -> np.ndarray:
    """`count` points of a quadratic curve from `a` (included) towards `b` (excluded), bowed
    outwards of a counter-clockwise outline by `bulge` times the chord."""
    chord = b - a
    control = 0.5 * (a + b) + bulge * np.array([chord[1], -chord[0]])
    t = np.linspace(0.0, 1.0, count, endpoint=False)[:, None]
    return (1 - t) ** 2 * a + 2 * (1 - t) * t * control + t**2 * b


def _resample(points: np.ndarray, keep: list[int], count: int) -> tuple[np.ndarray, list[int]]:
    """Resamples a closed polyline to `count` points, equally spaced between the kept ones.

    Returns the points and the indices of the kept points among them.
    """
    closed = np.vstack([points, points[:1]])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    marks = [*keep, len(points)]
    spans = np.array([arc[marks[i + 1]] - arc[marks[i]] for i in range(len(keep))])
    shares = spans / spans.sum() * count
    counts = np.maximum(np.floor(shares).astype(int), 1)
    for i in np.argsort(counts - shares)[: count - counts.sum()]:
        counts[i] += 1
    out, kept = [], []
    for i, n in enumerate(counts):
        kept.append(sum(len(o) for o in out))
        s = np.linspace(arc[marks[i]], arc[marks[i + 1]], n, endpoint=False)
        out.append(np.stack([np.interp(s, arc, closed[:, j]) for j in range(2)], axis=1))
    return np.vstack(out), kept


@functools.cache
def _leaf_design(shape: int) -> _LeafDesign:
    """Draws leaf `shape` from its own seeded stream (see _LeafDesign)."""
    rng = np.random.default_rng([0x49565921, shape])
    lobes = _LOBES[shape]
    lean = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0)  # asymmetry: > 0, the +y side larger
    three = lobes == 3
    lateral_angle = rng.uniform(0.86, 0.98) if three else rng.uniform(0.9, 1.02)
    lateral_radius = rng.uniform(0.7, 0.8)
    basal_angle, basal_radius = rng.uniform(1.45, 1.6), rng.uniform(0.4, 0.47)
    sinus_depth = rng.uniform(0.72, 0.78)  # shallow: broad triangular lobes
    basal_sinus_depth = rng.uniform(0.66, 0.74)
    auricle_z = rng.uniform(0.0, 0.025)
    bulge = rng.uniform(0.0, 0.04)
    basal_sides = {5: (1, -1), 4: (1 if lean > 0 else -1,), 3: ()}[lobes]

    terminal = _polar(0.04 * lean, 1.0)
    lateral = {
        s: _polar(s * lateral_angle + 0.06 * lean, lateral_radius * (1 + 0.06 * s * lean))
        for s in (1, -1)
    }
    basal = {s: _polar(s * basal_angle, basal_radius * (1 + 0.05 * s * lean)) for s in basal_sides}

    def sinus(a: np.ndarray, b: np.ndarray, depth: float) -> np.ndarray:
        """The sinus between tips a and b: on their mean direction, `depth` times their mean
        distance from the petiole."""
        angle = 0.5 * (np.arctan2(a[0], -a[1]) + np.arctan2(b[0], -b[1]))
        return _polar(angle, 0.5 * depth * (np.linalg.norm(a) + np.linalg.norm(b)))

    def chain(s: int) -> tuple[list[np.ndarray], list[bool], list[float]]:
        """Control points from the terminal tip to the petiole along side `s` of y, whether
        each stays sharp (lobe tips, the petiole), and the bulges of the edges between them."""
        points = [terminal, sinus(terminal, lateral[s], sinus_depth), lateral[s]]
        if s in basal:
            points += [sinus(lateral[s], basal[s], basal_sinus_depth), basal[s]]
        auricle = np.array([0.35 * points[-1][0], auricle_z + 0.01 * s * lean])
        points += [auricle, np.zeros(2)]
        sharp = [i % 2 == 0 for i in range(len(points) - 2)] + [False, True]
        shoulder = 0.18 if s in basal else 0.12
        return points, sharp, [bulge] * (len(points) - 3) + [shoulder, 0.14]

    right, right_sharp, right_bulges = chain(1)
    left, left_sharp, left_bulges = chain(-1)
    # Counter-clockwise from the terminal tip: up the +y side, down the -y side.
    points = right + left[-2:0:-1]
    sharp = right_sharp + left_sharp[-2:0:-1]
    bulges = right_bulges + left_bulges[::-1]
    dense, keep = [], []
    for i, p in enumerate(points):
        if sharp[i]:
            keep.append(40 * i)
        dense.append(_bulged_edge(p, points[(i + 1) % len(points)], bulges[i], 40))
    dense = np.vstack(dense)

    # Round the sinuses and auricles; lobe tips and the petiole stay sharp.
    index = np.arange(len(dense))
    weight = np.zeros(len(dense))
    for i in np.flatnonzero(~np.array(sharp)):
        d = np.abs((index - 40 * i + len(dense) // 2) % len(dense) - len(dense) // 2)
        weight = np.maximum(weight, np.clip(1.0 - d / 8.0, 0.0, 1.0))
    for _ in range(20):
        neighbours = 0.5 * (np.roll(dense, 1, axis=0) + np.roll(dense, -1, axis=0))
        dense = dense + 0.5 * weight[:, None] * (neighbours - dense)

    outline, kept = _resample(dense, keep, _OUTLINE_POINTS)
    petiole = kept[sum(right_sharp) - 1]  # the last kept point of the +y side
    outline = outline - outline[petiole]
    outline /= -outline[:, 1].min()
    width = rng.uniform(1.0, 1.14) if three else rng.uniform(0.92, 1.14)
    outline[:, 0] *= width / np.ptp(outline[:, 0])
    tips = np.array([outline[k] for k in kept if k != petiole])
    # The fan centre on the midline that sees the outline's vertices at the widest angles.
    centres = np.stack([np.zeros(41), np.linspace(-0.6, -0.1, 41)], axis=1)
    steps = [np.diff(np.unwrap(np.arctan2(*(outline - c).T[::-1]))).min() for c in centres]
    assert max(steps) > 0, f"leaf {shape} is not star-shaped about any fan centre"
    assert outline[:, 1].max() <= 0.05, f"leaf {shape}: base above z = 0.05"
    return _LeafDesign(
        outline=outline,
        tips=tips,
        fan_centre=centres[int(np.argmax(steps))],
        tone=_TONES[shape],
        fold=rng.uniform(0.03, 0.05),
        curl=rng.uniform(0.006, 0.016),
        twist=rng.uniform(-0.01, 0.01),
        seed=int(rng.integers(2**31)),
    )


def ivy_leaf_outline(shape: int) -> np.ndarray:
    """The outline of leaf `shape` in its frame L at unit length.

    Returns:
        (y, z) in L, array shape (n, 2), counter-clockwise in the (y, z) plane (seen from +x): the
        petiole's point (0, 0) is a vertex, the tip lies at z = -1 and the base at z <= 0.05.

    Raises:
        InputError: If `shape` is not an integer in [0, IVY_SHAPES).
    """
    return _leaf_design(_check_index(shape, "shape", IVY_SHAPES)).outline.copy()


def ivy_leaf_width(shape: int) -> float:
    """Largest extent along y of leaf `shape` over its length (0.92-1.14; three-lobed leaves,
    nearly heart-shaped, 1.0-1.14)."""
    return float(np.ptp(ivy_leaf_outline(shape)[:, 0]))


def ivy_leaf_area(shape: int) -> float:
    """Area of leaf `shape` at unit length (multiply by the length squared for m^2)."""
    y, z = ivy_leaf_outline(shape).T
    return float(0.5 * np.sum(y * np.roll(z, -1) - np.roll(y, -1) * z))


def ivy_leaf_centroid(shape: int) -> tuple[float, float]:
    """(y, z) of the area centroid of leaf `shape` at unit length, in frame L."""
    y, z = ivy_leaf_outline(shape).T
    cross = y * np.roll(z, -1) - np.roll(y, -1) * z
    area6 = 3.0 * np.sum(cross)
    return (
        float(np.sum((y + np.roll(y, -1)) * cross) / area6),
        float(np.sum((z + np.roll(z, -1)) * cross) / area6),
    )


# --------------------------------------------------------------------------- leaf surfaces


def _leaf_grid(design: _LeafDesign) -> tuple[np.ndarray, np.ndarray]:
    """(y, z) vertices (rings from the fan centre to the outline) and triangles of a leaf,
    counter-clockwise in the (y, z) plane (seen from +x)."""
    centre = design.fan_centre
    n = len(design.outline)
    rings = [centre + t * (design.outline - centre) for t in np.arange(1, _RINGS + 1) / _RINGS]
    points = np.vstack([centre[None], *rings])
    i = np.arange(n)
    j = (i + 1) % n
    triangles = [np.stack([np.zeros(n, int), 1 + i, 1 + j], axis=1)]
    for r in range(_RINGS - 1):
        inner, outer = 1 + r * n, 1 + (r + 1) * n
        triangles.append(np.stack([inner + i, outer + i, outer + j], axis=1))
        triangles.append(np.stack([inner + i, outer + j, inner + j], axis=1))
    return points, np.vstack(triangles)


def _leaf_bend(design: _LeafDesign, yz: np.ndarray) -> np.ndarray:
    """x of the leaf's mid surface at (y, z): a V along the midrib (the halves towards -x),
    the tip curled towards +x and a slight twist."""
    y, z = yz.T
    return -design.fold * np.sqrt(y**2 + 0.02**2) + design.curl * z**2 - design.twist * y * z


def _leaf_uv(yz: np.ndarray) -> np.ndarray:
    """OBJ texture coordinates (u to the image's right, v up) of points (y, z) of frame L."""
    return np.stack(
        [
            0.5 - yz[:, 0] / _LEAF_TEXTURE_SPAN,
            (yz[:, 1] - _LEAF_TEXTURE_BOTTOM) / _LEAF_TEXTURE_SPAN,
        ],
        axis=1,
    )


def _leaf_pixels(yz: np.ndarray) -> np.ndarray:
    """(column, row) in the leaf texture of points (y, z)."""
    uv = _leaf_uv(np.atleast_2d(yz))
    return np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1) * _LEAF_TEXTURE_PX - 0.5


def _smooth_noise(rng: np.random.Generator, size: tuple[int, int], cells: int) -> np.ndarray:
    """Zero-mean noise of unit spread varying over about size / cells pixels."""
    coarse = rng.normal(0.0, 1.0, (cells, cells))
    return cv2.resize(coarse, (size[1], size[0]), interpolation=cv2.INTER_CUBIC)


def _vein_paths(design: _LeafDesign, rng: np.random.Generator) -> list[tuple[np.ndarray, int]]:
    """Polylines (y, z) of the veins with their width in pixels: one from the petiole to each
    lobe tip, bowed a little, and side veins branching from them towards the margin."""
    paths = []
    for k, tip in enumerate(design.tips):
        length = np.linalg.norm(tip)
        across = np.array([-tip[1], tip[0]]) / length
        t = np.linspace(0.0, 0.94, 24)[:, None]
        primary = t * tip + 4 * t * (1 - t) * rng.uniform(-0.03, 0.03) * length * across
        paths.append((primary, 2))
        starts = (0.22, 0.4, 0.56, 0.72) if k == 0 else (0.3, 0.52, 0.72)
        for start in starts + rng.uniform(-0.04, 0.04, len(starts)):
            root = start * tip
            for side in (1, -1):
                spread = rng.uniform(0.5, 0.75)  # rad off the primary, towards its tip
                reach = rng.uniform(0.22, 0.32) * length * (1.0 - 0.6 * start)
                u = np.linspace(0.0, 1.0, 8)[:, None]
                direction = np.cos(spread) * tip / length + side * np.sin(spread) * across
                bend = 0.35 * u * tip / length  # curves towards the lobe's tip
                paths.append((root + reach * u * (direction + bend), 1))
    return paths


def _leaf_texture(design: _LeafDesign, side: str) -> np.ndarray:
    """The RGB texture of one side ("front" or "back") of a leaf, uint8 (256, 256, 3)."""
    rng = np.random.default_rng([design.seed, side == "back"])
    size = (_LEAF_TEXTURE_PX, _LEAF_TEXTURE_PX)
    base = _DARK_GREEN + design.tone * (_LIGHT_GREEN - _DARK_GREEN)
    if side == "back":
        base = 0.5 * base + 0.5 * _UNDERSIDE_GREY
    shade = 1.0 + 0.07 * _smooth_noise(rng, size, 6) + 0.03 * _smooth_noise(rng, size, 24)
    image = base[None, None, :] * shade[..., None]

    outline_px = _leaf_pixels(design.outline)
    blade = np.zeros(size, np.uint8)
    cv2.fillPoly(blade, [np.round(outline_px * 16).astype(np.int32)], 255, cv2.LINE_AA, shift=4)
    # Slightly darker towards the margin.
    inside = cv2.distanceTransform((blade > 127).astype(np.uint8), cv2.DIST_L2, 5)
    image *= (0.9 + 0.1 * np.clip(inside / 12.0, 0.0, 1.0))[..., None]

    veins = np.zeros(size, np.float32)
    for path, width in _vein_paths(design, rng):
        pts = np.round(_leaf_pixels(path) * 16).astype(np.int32)
        cv2.polylines(veins, [pts], False, 1.0, width, cv2.LINE_AA, shift=4)
    veins = cv2.GaussianBlur(veins, (3, 3), 0) * (0.75 if side == "front" else 0.9)
    image += veins[..., None] * (_VEIN - image) * 0.8

    if side == "front":  # baked sheen: soft mottled lighter patches on the two halves
        gloss = np.zeros(size, np.float32)
        for s in (1, -1):
            centre = _leaf_pixels([s * rng.uniform(0.12, 0.25), -rng.uniform(0.3, 0.6)])[0]
            axes = (int(rng.uniform(12, 20)), int(rng.uniform(35, 55)))
            angle = float(s * rng.uniform(15, 40))
            cv2.ellipse(gloss, tuple(int(c) for c in centre), axes, angle, 0, 360, 1.0, -1)
        mottle = np.clip(0.7 + 0.5 * _smooth_noise(rng, size, 10), 0.0, 1.0)
        gloss = cv2.GaussianBlur(gloss, (0, 0), 10.0) * mottle * rng.uniform(0.3, 0.45)
        image += gloss[..., None] * (_SHEEN - image)

    # Outside the blade: the blade's mean colour, so filtering at the rim stays green.
    mean = image[blade > 127].mean(axis=0)
    alpha = (blade.astype(np.float32) / 255.0)[..., None]
    image = alpha * image + (1.0 - alpha) * mean
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------- the sheet


def _sheet_grid() -> tuple[np.ndarray, np.ndarray]:
    """(y, z) vertices of the sheet's grid and its triangles, counter-clockwise seen from -x."""
    ny, nz = _SHEET_GRID
    width, height = SHEET_SIZE
    y, z = np.meshgrid(
        np.linspace(width / 2, -width / 2, ny), np.linspace(-height / 2, height / 2, nz)
    )
    points = np.stack([y.ravel(), z.ravel()], axis=1)
    a = (np.arange(nz - 1)[:, None] * ny + np.arange(ny - 1)[None, :]).ravel()
    b, c, d = a + 1, a + ny + 1, a + ny
    return points, np.vstack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _sheet_folds(variant: int, yz: np.ndarray) -> np.ndarray:
    """x of sheet `variant` at (y, z), metres: broad vertical undulations, narrow vertical
    creases fading along their length and a few diagonal ones; mean 0, |x| at most
    SHEET_FOLD_DEPTH."""
    rng = np.random.default_rng([0x53484545, variant])
    y, z = yz.T
    height = SHEET_SIZE[1]
    x = np.zeros(len(yz))
    for kind, count, widths, depths in (
        ("broad", rng.integers(2, 4), (0.05, 0.1), (0.005, 0.012)),
        ("crease", rng.integers(6, 10), (0.012, 0.025), (0.006, 0.015)),
    ):
        for _ in range(int(count)):
            y0 = rng.uniform(-0.62, 0.62)
            lean = rng.uniform(-0.08, 0.08)
            period, phase = rng.uniform(0.5, 1.0), rng.uniform(0.0, 2 * np.pi)
            wave = rng.uniform(0.003, 0.01) * np.sin(2 * np.pi * z / period + phase)
            width = rng.uniform(*widths)
            top = rng.uniform(0.2, 0.55) if kind == "crease" else height
            length = rng.uniform(0.5, 1.1) * height
            along = np.clip((top - z) / length, 0.0, 1.0)
            fade = np.where(z > top, np.exp(-(((z - top) / 0.1) ** 2)), 1.0 - along**2)
            across = (y - y0 - lean * z - wave) / width
            depth = rng.choice([-1.0, 1.0]) * rng.uniform(*depths)
            x += depth * fade * np.exp(-0.5 * across**2)
    for _ in range(int(rng.integers(1, 4))):  # diagonal creases
        centre = rng.uniform([-0.5, -0.4], [0.5, 0.4])
        angle = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 0.7)  # rad from vertical
        along_axis = np.array([np.sin(angle), np.cos(angle)])
        across_axis = np.array([along_axis[1], -along_axis[0]])
        rel = yz - centre
        s = rel @ along_axis / rng.uniform(0.15, 0.3)
        t = rel @ across_axis / rng.uniform(0.025, 0.045)
        x += rng.choice([-1.0, 1.0]) * rng.uniform(0.004, 0.008) * np.exp(-0.5 * (s**2 + t**2))
    x -= x.mean()
    return x * min(1.0, SHEET_FOLD_DEPTH / np.abs(x).max())


def _sheet_texture() -> np.ndarray:
    """Faint off-white cloth: slubs along the threads and a mottle, uint8 (432, 512, 3)."""
    rng = np.random.default_rng(0x434C4F54)
    height, width = _SHEET_TEXTURE_SIZE
    warp = cv2.GaussianBlur(rng.normal(0.0, 1.0, (1, width)), (0, 0), 1.0)
    weft = cv2.GaussianBlur(rng.normal(0.0, 1.0, (height, 1)), (0, 0), 1.0)
    shade = 0.8 * warp + 0.8 * weft + 2.5 * _smooth_noise(rng, (height, width), 8)
    tint = np.array([1.0, 1.0, 1.15])  # the blue channel varies a little more: cloth, not paper
    image = _CLOTH[None, None, :] + shade[..., None] * tint
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------- files


def _vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals of counter-clockwise triangles."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    face = np.cross(b - a, c - a)
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, triangles[:, k], face)
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def _numbers(rows: np.ndarray, decimals: int) -> list[str]:
    """Rows formatted with `decimals` decimals, negative zero written as 0."""
    rows = np.round(rows, decimals) + 0.0
    return [" ".join(f"{v:.{decimals}f}" for v in row) for row in rows]


def _obj_text(
    name: str, material: str, vertices: np.ndarray, uv: np.ndarray, triangles: np.ndarray
) -> str:
    """OBJ text of object `name`: vertices, texture coordinates and vertex normals (one of each
    per vertex) and counter-clockwise triangles, drawn with `material` from `material`.mtl."""
    normals = _vertex_normals(vertices, triangles)
    lines = [
        "# generated by rgb2dmp.diagrams.unveil.ivy_meshes",
        f"mtllib {material}.mtl",
        f"o {name}",
        *(f"v {row}" for row in _numbers(vertices, 5)),
        *(f"vt {row}" for row in _numbers(uv, 5)),
        *(f"vn {row}" for row in _numbers(normals, 4)),
        f"usemtl {material}",
        *("f " + " ".join(f"{i}/{i}/{i}" for i in tri + 1) for tri in triangles),
    ]
    return "\n".join(lines) + "\n"


def _mtl_text(name: str, texture: str) -> str:
    """MTL text of material `name`: white diffuse under the texture file `texture` (a file name
    in the MTL's folder), no specular."""
    return f"newmtl {name}\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {texture}\n"


def _write_file(path: Path, data: bytes) -> Path:
    """Writes `data` to `path` through a temporary file, so a reader sees old or new bytes."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


def _png_bytes(image: np.ndarray) -> bytes:
    """PNG bytes of an RGB uint8 image."""
    ok, data = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    assert ok
    return data.tobytes()


def _leaf_name(shape: int, side: str) -> str:
    return f"ivy_leaf_{shape:02d}_{side}"


def ivy_leaf_meshes(shape: int) -> tuple[Path, Path]:
    """(front, back) OBJ paths of leaf `shape` in the committed library (absolute).

    Raises:
        InputError: If `shape` is not an integer in [0, IVY_SHAPES).
    """
    shape = _check_index(shape, "shape", IVY_SHAPES)
    return tuple(IVY_DIR / f"{_leaf_name(shape, side)}.obj" for side in ("front", "back"))


def sheet_mesh(variant: int) -> Path:
    """OBJ path of sheet `variant` in the committed library (absolute).

    Raises:
        InputError: If `variant` is not an integer in [0, SHEET_VARIANTS).
    """
    return IVY_DIR / f"sheet_{_check_index(variant, 'variant', SHEET_VARIANTS)}.obj"


def _leaf_files(shape: int) -> dict[str, bytes]:
    """File name -> bytes of the front and back OBJ, MTL and PNG of leaf `shape`."""
    design = _leaf_design(shape)
    yz, triangles = _leaf_grid(design)
    mid = _leaf_bend(design, yz)
    files = {}
    for side, offset in (("front", -0.5), ("back", 0.5)):
        name = _leaf_name(shape, side)
        vertices = np.column_stack([mid + offset * LEAF_SEPARATION, yz])
        # Counter-clockwise seen from the side the surface faces.
        tris = triangles[:, ::-1] if side == "front" else triangles
        files[f"{name}.obj"] = _obj_text(name, name, vertices, _leaf_uv(yz), tris).encode()
        files[f"{name}.mtl"] = _mtl_text(name, f"{name}.png").encode()
        files[f"{name}.png"] = _png_bytes(_leaf_texture(design, side))
    return files


def _sheet_files() -> dict[str, bytes]:
    """File name -> bytes of every sheet variant's OBJ and their shared MTL and PNG."""
    yz, triangles = _sheet_grid()
    width, height = SHEET_SIZE
    uv = np.stack([0.5 - yz[:, 0] / width, 0.5 + yz[:, 1] / height], axis=1)
    files = {
        "sheet.mtl": _mtl_text("sheet", "sheet.png").encode(),
        "sheet.png": _png_bytes(_sheet_texture()),
    }
    for variant in range(SHEET_VARIANTS):
        vertices = np.column_stack([_sheet_folds(variant, yz), yz])
        text = _obj_text(f"sheet_{variant}", "sheet", vertices, uv, triangles)
        files[f"sheet_{variant}.obj"] = text.encode()
    return files


def write_ivy_library(folder: str | os.PathLike) -> list[Path]:
    """Writes every leaf shape and sheet variant (OBJ, MTL, PNG) into `folder`.

    The same files, byte for byte, on every call; existing files of the same names are
    replaced, others are left alone.

    Returns:
        The written paths (absolute), sorted.
    """
    folder = Path(folder).resolve()
    if folder.exists() and not folder.is_dir():
        raise InputError(f"folder: expected a folder, got the file {str(folder)!r}")
    folder.mkdir(parents=True, exist_ok=True)
    files = _sheet_files()
    for shape in range(IVY_SHAPES):
        files.update(_leaf_files(shape))
    return sorted(_write_file(folder / name, data) for name, data in files.items())


def main(argv: list[str] | None = None) -> int:
    """``--write [--folder FOLDER]``: writes the library (default models/ivy) and prints the
    written paths; refused input ends with one line and exit status 2."""
    parser = argparse.ArgumentParser(
        prog="python -m rgb2dmp.diagrams.unveil.ivy_meshes",
        description="Regenerates the ivy leaf and sheet meshes.",
    )
    parser.add_argument("--write", action="store_true", help="write the library into FOLDER")
    parser.add_argument("--folder", type=Path, default=IVY_DIR, help="default: models/ivy")
    args = parser.parse_args(argv)
    if not args.write:
        parser.error("nothing to do: pass --write")
    try:
        written = write_ivy_library(args.folder)
    except InputError as error:
        parser.error(str(error))
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
