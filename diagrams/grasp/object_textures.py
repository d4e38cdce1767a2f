"""Textures of the everyday objects, drawn with numpy and OpenCV from seeded streams: RGB uint8
images, shape (H, W, 3), row 0 at the top (OBJ's v = 1).

Two finishes: a "print" texture carries its own colours (labels, cardboard, fruit skins) and is
shown as drawn but for a little brightness; a "tinted" texture is light (glaze, plastic, paint,
paper) and the scene multiplies it by a colour of its own (`rgb2dmp.diagrams.grasp.
everyday_shapes`), so one texture gives objects of many colours.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = [
    "box_print",
    "box_regions",
    "cover_texture",
    "felt_texture",
    "glaze_texture",
    "label_texture",
    "peel_texture",
    "plastic_texture",
    "png_bytes",
    "stone_texture",
    "toy_ball_texture",
    "wood_texture",
]

_PRINT_COLOURS = np.array(
    [
        (200, 30, 35),
        (20, 70, 160),
        (245, 190, 20),
        (30, 130, 60),
        (240, 240, 235),
        (120, 40, 130),
        (240, 120, 20),
        (35, 35, 40),
        (90, 180, 210),
        (150, 90, 50),
        (230, 90, 140),
        (110, 160, 40),
    ],
    dtype=float,
)
"""Inks of the printed labels and boxes."""


def png_bytes(image: np.ndarray) -> bytes:
    """PNG bytes of an RGB uint8 image."""
    ok, data = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    assert ok
    return data.tobytes()


def _noise(rng: np.random.Generator, hw, cells: int) -> np.ndarray:
    """Zero-mean noise of unit spread varying over about (H, W) / cells pixels."""
    coarse = rng.normal(0.0, 1.0, (cells, cells))
    return cv2.resize(coarse, (int(hw[1]), int(hw[0])), interpolation=cv2.INTER_CUBIC)


def _finish(image: np.ndarray) -> np.ndarray:
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


def _inks(rng: np.random.Generator, count: int) -> list[tuple[int, int, int]]:
    """`count` different inks."""
    picks = rng.choice(len(_PRINT_COLOURS), size=count, replace=False)
    return [tuple(int(c) for c in _PRINT_COLOURS[k]) for k in picks]


def _text_lines(rng, image, x0, y0, x1, y1, ink, rows: int) -> None:
    """Rows of short dark bars, like small print, inside the box (x0, y0)-(x1, y1) px."""
    h = max(1, int((y1 - y0) / (2 * rows)))
    for r in range(rows):
        y = int(y0 + (2 * r + 0.5) * (y1 - y0) / (2 * rows))
        x = x0
        while x < x1 - 4:
            w = int(rng.integers(3, max(4, (x1 - x0) // 3)))
            cv2.rectangle(image, (int(x), y), (int(min(x + w, x1)), y + h - 1), ink, -1)
            x += w + int(rng.integers(2, 5))


def _logo(rng, image, centre, radius: float, inks) -> None:
    """A round or oval emblem with an inner mark."""
    cx, cy = (int(c) for c in centre)
    axes = (int(radius * rng.uniform(0.8, 1.3)), int(radius))
    cv2.ellipse(image, (cx, cy), axes, 0, 0, 360, inks[0], -1, cv2.LINE_AA)
    inner = (max(1, int(axes[0] * 0.6)), max(1, int(axes[1] * 0.35)))
    cv2.ellipse(
        image, (cx, cy), inner, float(rng.uniform(-20, 20)), 0, 360, inks[1], -1, cv2.LINE_AA
    )


def label_texture(rng: np.random.Generator, hw=(96, 256)) -> np.ndarray:
    """A can's or bottle's label (print): a background ink, bands, an emblem on the front and
    small print and a white panel on the back. u wraps around the object."""
    h, w = hw
    ground, band, mark, accent = _inks(rng, 4)
    image = np.empty((h, w, 3), np.uint8)
    image[:] = ground
    for _ in range(int(rng.integers(1, 3))):
        y = int(rng.uniform(0.05, 0.8) * h)
        cv2.rectangle(image, (0, y), (w - 1, y + int(rng.uniform(0.06, 0.16) * h)), band, -1)
    _logo(rng, image, (0.25 * w, 0.5 * h), 0.3 * h, [mark, accent])
    cv2.rectangle(
        image, (int(0.62 * w), int(0.2 * h)), (int(0.88 * w), int(0.8 * h)), (245, 245, 240), -1
    )
    _text_lines(
        rng, image, int(0.64 * w), int(0.25 * h), int(0.86 * w), int(0.75 * h), (40, 40, 40), 5
    )
    shade = 8 * _noise(rng, hw, 6)[..., None]
    return _finish(image + shade)


def _box_pixels(size, px_per_m: float) -> tuple[int, int, int]:
    """The (x, y, z) extents of a box's faces in texture pixels."""
    return tuple(max(8, int(round(s * px_per_m))) for s in size)


def box_regions(size, px_per_m: float) -> list[tuple[float, float, float, float]]:
    """The texture region (u0, v0, u1, v1) of each face of a box of `size` (x, y, z) m, in the
    order of `object_meshes.BOX_FACES`, for `box_print`'s layout: the sides wrap around in a
    band (+y, +x, -y, -x, each its own width along the box) above the top and bottom panels."""
    a, b, c = _box_pixels(size, px_per_m)
    width, height = 2 * (a + b), c + b

    def region(x0, x1, y0, y1):  # pixels -> (u0, v0, u1, v1), v up
        return (x0 / width, 1 - y1 / height, x1 / width, 1 - y0 / height)

    return [
        region(a, a + b, 0, c),
        region(2 * a + b, width, 0, c),
        region(0, a, 0, c),
        region(a + b, 2 * a + b, 0, c),
        region(0, a, c, c + b),
        region(a, 2 * a, c, c + b),
    ]


def box_print(rng: np.random.Generator, size, px_per_m: float) -> np.ndarray:
    """The printed cardboard (print) of a box of `size` (x, y, z) m in `box_regions`' layout:
    the wide sides carry the emblem, the narrow ones small print and one a bar code."""
    a, b, c = _box_pixels(size, px_per_m)
    width, height = 2 * (a + b), c + b
    ground, band, mark, accent = _inks(rng, 4)
    image = np.empty((height, width, 3), np.uint8)
    image[:] = ground
    columns = {"+y": (0, a), "+x": (a, a + b), "-y": (a + b, 2 * a + b), "-x": (2 * a + b, width)}
    stripe = int(rng.uniform(0.55, 0.8) * c)
    cv2.rectangle(image, (0, stripe), (width - 1, stripe + max(2, c // 8)), band, -1)
    wide, narrow = (("+y", "-y"), ("+x", "-x")) if a >= b else (("+x", "-x"), ("+y", "-y"))
    for face in wide:
        x0, x1 = columns[face]
        _logo(rng, image, ((x0 + x1) / 2, 0.35 * c), 0.22 * min(x1 - x0, c), [mark, accent])
        _text_lines(rng, image, x0 + 4, int(0.62 * c), x1 - 4, int(0.9 * c), accent, 2)
    for k, face in enumerate(narrow):
        x0, x1 = columns[face]
        cv2.rectangle(image, (x0 + 2, int(0.1 * c)), (x1 - 3, int(0.5 * c)), (245, 245, 240), -1)
        _text_lines(rng, image, x0 + 4, int(0.13 * c), x1 - 5, int(0.47 * c), (40, 40, 40), 4)
        if k == 0:
            _bar_code(rng, image, x0 + 3, int(0.58 * c), x1 - 4, int(0.58 * c) + max(6, c // 6))
    # Top and bottom panels below the band: a flap seam across each.
    for x0 in (0, a):
        y = c + b // 2
        cv2.line(image, (x0 + 2, y), (x0 + a - 3, y), tuple(0.8 * np.array(ground)), 1)
    _text_lines(rng, image, a + 3, c + 3, 2 * a - 3, c + b // 3, (60, 60, 60), 1)
    return _finish(image + 5 * _noise(rng, (height, width), 24)[..., None])


def _bar_code(rng, image, x0: int, y0: int, x1: int, y1: int) -> None:
    """A white patch with black bars of random widths."""
    cv2.rectangle(image, (x0, y0), (x1, y1), (250, 250, 250), -1)
    x = x0 + 2
    while x < x1 - 3:
        bar = int(rng.integers(1, 3))
        cv2.rectangle(image, (x, y0 + 2), (x + bar - 1, y1 - 2), (20, 20, 20), -1)
        x += bar + int(rng.integers(1, 3))


def glaze_texture(rng: np.random.Generator, variant: int, inner_v: float, hw=(128, 128)):
    """A mug's glaze (tinted): near white with speckles (variant 0), bands near the rim
    (variant 1) or dots (variant 2) outside, plain inside (v above `inner_v`)."""
    h, w = hw
    image = np.full((h, w, 3), 238.0)
    image += 6 * _noise(rng, hw, 8)[..., None]
    speckle = rng.random((h, w)) < 0.01
    image[speckle] -= 70
    inside_rows = int((1 - inner_v) * h)  # rows above this one show the inside
    if variant == 1:
        for f in (0.3, 0.42):
            y = inside_rows + int(f * (h - inside_rows))
            cv2.rectangle(image, (0, y), (w - 1, y + 3), (150, 150, 150), -1)
    elif variant == 2:
        for _ in range(40):
            x, y = int(rng.integers(0, w)), int(rng.integers(inside_rows + 8, h - 8))
            cv2.circle(image, (x, y), int(rng.integers(2, 4)), (170, 170, 170), -1, cv2.LINE_AA)
    image[:inside_rows] = 232 + 4 * _noise(rng, (inside_rows, w), 4)[..., None]
    return _finish(image)


def plastic_texture(rng: np.random.Generator, hw=(64, 64)) -> np.ndarray:
    """A bottle's plastic or glass (tinted): light with soft vertical highlights."""
    h, w = hw
    u = np.arange(w) / w
    light = 215 + 30 * np.exp(-(((u - 0.3) / 0.05) ** 2)) + 15 * np.exp(-(((u - 0.8) / 0.08) ** 2))
    image = np.broadcast_to(light[None, :, None], (h, w, 3)) + 3 * _noise(rng, hw, 4)[..., None]
    return _finish(image)


def _sphere_directions(hw) -> np.ndarray:
    """Unit directions (H, W, 3) of a sphere texture's pixels (u = azimuth, v = polar angle
    from the bottom pole; row 0 the top)."""
    h, w = hw
    u = (np.arange(w) + 0.5) / w * 2 * np.pi
    t = np.pi - (np.arange(h) + 0.5) / h * np.pi
    t, u = np.meshgrid(t, u, indexing="ij")
    return np.stack([np.sin(t) * np.cos(u), np.sin(t) * np.sin(u), -np.cos(t)], axis=-1)


def felt_texture(rng: np.random.Generator, hw=(96, 192)) -> np.ndarray:
    """A tennis ball (print): fuzzy yellow-green felt with its white seam."""
    d = _sphere_directions(hw)
    s = np.linspace(0, 2 * np.pi, 400)
    curve = np.stack(
        [
            0.75 * np.cos(s) + 0.25 * np.cos(3 * s),
            0.75 * np.sin(s) - 0.25 * np.sin(3 * s),
            0.66 * np.sin(2 * s),
        ],
        axis=1,
    )
    curve /= np.linalg.norm(curve, axis=1, keepdims=True)
    closest = (d.reshape(-1, 3) @ curve.T).max(axis=1).reshape(hw)
    seam = np.clip((closest - 0.9985) / 0.0008, 0.0, 1.0)[..., None]
    felt = np.array([205.0, 220.0, 60.0]) + 10 * _noise(rng, hw, 12)[..., None]
    felt += rng.normal(0, 6.0, hw + (1,))
    return _finish(felt * (1 - seam) + 240 * seam)


def toy_ball_texture(rng: np.random.Generator, hw=(96, 192)) -> np.ndarray:
    """A toy ball (print): segments of two to four inks around it and a white band."""
    h, w = hw
    inks = _inks(rng, int(rng.integers(2, 5)))
    image = np.empty((h, w, 3), float)
    for k in range(w):
        image[:, k] = inks[(k * len(inks) * 2 // w) % len(inks)]
    if rng.random() < 0.5:
        image[h // 2 - h // 14 : h // 2 + h // 14] = 240
    return _finish(image + 5 * _noise(rng, hw, 6)[..., None])


def peel_texture(rng: np.random.Generator, fruit: str, hw=(96, 192)) -> np.ndarray:
    """A fruit's skin (print): "orange", "mandarin", "lemon" (pitted peel) or "apple" (red over
    yellow-green, streaked, with pale dots)."""
    h, w = hw
    fine = rng.normal(0, 1.0, hw)
    fine = cv2.GaussianBlur(fine, (0, 0), 0.8)
    if fruit == "apple":
        v = 1 - (np.arange(h) + 0.5) / h  # 0 bottom .. 1 top
        blush = np.clip(
            0.6 + 0.5 * _noise(rng, hw, 5) + 0.3 * np.cos(np.pi * (v[:, None] - 0.55)), 0, 1
        )
        streaks = 0.15 * _noise(rng, (h, 4 * w), 60)[:, ::4]
        red = np.array([170.0, 25.0, 30.0])
        green = np.array([190.0, 190.0, 60.0])
        mix = np.clip(blush + streaks, 0, 1)[..., None]
        image = red * mix + green * (1 - mix)
        dots = rng.random(hw) < 0.004
        image[dots] = image[dots] * 0.4 + 150
        return _finish(image + 4 * fine[..., None])
    base = {
        "orange": (235.0, 130.0, 25.0),
        "mandarin": (240.0, 110.0, 15.0),
        "lemon": (240.0, 215.0, 50.0),
    }[fruit]
    image = np.array(base) * (1 + 0.05 * _noise(rng, hw, 6)[..., None]) + 9 * fine[..., None]
    return _finish(image)


def wood_texture(rng: np.random.Generator, hw=(64, 64)) -> np.ndarray:
    """A painted wooden block (tinted): light, with faint grain along u."""
    h, w = hw
    rows = np.arange(h)[:, None] + 4 * _noise(rng, hw, 3)
    grain = np.sin(rows * rng.uniform(0.6, 1.0)) * 6
    return _finish(225 + grain[..., None] + 3 * _noise(rng, hw, 10)[..., None])


def stone_texture(rng: np.random.Generator, hw=(64, 64)) -> np.ndarray:
    """An irregular object's surface (tinted): mottled light grey."""
    mottle = 14 * _noise(rng, hw, 6) + 6 * _noise(rng, hw, 16)
    return _finish(205 + mottle[..., None] + rng.normal(0, 2.0, tuple(hw) + (1,)))


def cover_texture(rng: np.random.Generator, hw=(128, 96)) -> np.ndarray:
    """A book's cover (tinted): light, a title block and an emblem or a frame."""
    h, w = hw
    image = np.full((h, w, 3), 232.0) + 4 * _noise(rng, hw, 5)[..., None]
    ink = (90.0, 90.0, 90.0)
    y = int(rng.uniform(0.1, 0.25) * h)
    cv2.rectangle(image, (int(0.12 * w), y), (int(0.88 * w), y + h // 10), ink, -1)
    if rng.random() < 0.5:
        cv2.circle(
            image, (w // 2, int(0.62 * h)), int(0.22 * w), (150.0, 150.0, 150.0), -1, cv2.LINE_AA
        )
    else:
        cv2.rectangle(image, (6, 6), (w - 7, h - 7), (130.0, 130.0, 130.0), 2)
    _text_lines(rng, image, int(0.2 * w), int(0.86 * h), int(0.8 * w), int(0.93 * h), ink, 1)
    return _finish(image)
