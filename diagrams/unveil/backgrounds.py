"""Backboard textures for the vine scene, generated procedurally from a seed.

Two kinds, each a plain RGB image drawn with OpenCV from ``numpy.random.default_rng(seed)``
only, so one kind and seed always give the same pixels:

* "busy" imitates what stands behind a real vine row: a canopy of overlapping leaves in many
  greens, patches of sky and soil, dark gaps, wires and posts. The busy-background success
  table uses four of them (seeds 0-3), committed as ``models/textures/busy_<seed>.png``.
* "shapes" is a distractor for domain randomisation: a colour gradient under rectangles,
  ellipses, stripes and lines of any colour (greens and browns included), nothing vine-like.

:func:`texture_path` writes any other kind and seed into a cache folder on demand.

A third kind of background, "photo", is one of the user's own photographs
(``--background-images DIR``): :func:`photo_files` lists the usable images of a folder (PNG or
JPEG that OpenCV reads, at least :data:`MIN_PHOTO_SIDE_PX` a side, sorted by name),
:func:`pick_photo` takes one by the scene seed, and :func:`photo_texture_path` writes it,
centre-cropped to the board's aspect and resized to :data:`TEXTURE_SIZE`, into the texture cache
under a name made of the photograph's content hash and byte size, so equal names hold equal
pixels and processes sharing the cache never write one another's textures.
Drake's SDFormat parser takes a PNG as ``<drake:diffuse_map>`` (a URI: ``file://`` or
``package://``) under ``//visual/material``; RenderEngineVtk stretches it over each face of a
box, so the texture's aspect ratio should match the backboard face (width along world y,
height along world z).
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.models import MODELS_DIR
from rgb2dmp.system.atomic_files import write_atomic
from rgb2dmp.system.errors import InputError

__all__ = [
    "BACKGROUNDS",
    "COMMITTED_TEXTURE_SEEDS",
    "MIN_PHOTO_SIDE_PX",
    "PHOTO_BACKGROUND",
    "PHOTO_SUFFIXES",
    "PROCEDURAL_BACKGROUNDS",
    "TEXTURE_SIZE",
    "TEXTURE_KINDS",
    "committed_texture_path",
    "default_texture_cache_dir",
    "make_busy_texture",
    "make_shapes_texture",
    "make_texture",
    "photo_files",
    "photo_texture",
    "photo_texture_path",
    "pick_photo",
    "texture_path",
    "write_texture",
]

TEXTURE_SIZE = (640, 768)
"""(height, width) in pixels of the default texture; 1.2 m x 1.0 m backboard -> ~1.6 mm/px."""

COMMITTED_TEXTURE_SEEDS = (0, 1, 2, 3)
"""Seeds whose textures are committed under ``models/textures/``."""

TEXTURE_KINDS = ("busy", "shapes")
"""Kinds of texture :func:`make_texture` draws."""

PROCEDURAL_BACKGROUNDS = ("white", *TEXTURE_KINDS)
"""Backboard looks the project draws itself: plain white or one of the texture kinds."""

PHOTO_BACKGROUND = "photo"
"""The backboard look of one of the user's own photographs (`pick_photo`)."""

BACKGROUNDS = (*PROCEDURAL_BACKGROUNDS, PHOTO_BACKGROUND)
"""Backboard looks of a vine scene."""

PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg")
"""File name endings (any case) of the photographs `photo_files` reads."""

MIN_PHOTO_SIDE_PX = 64
"""Shortest side (pixels) of a usable photograph."""

_PHOTO_STREAM = 0x50484F54  # "PHOT": the photo pick's stream, apart from the scene's draws

TEXTURES_DIR = MODELS_DIR / "textures"

# Palette (RGB, 0-255): canopy greens, dry leaves and soil, sky, shadow.
_GREENS = np.array(
    [[34, 80, 30], [58, 110, 40], [90, 140, 50], [120, 160, 70], [45, 95, 55], [150, 175, 90]],
    dtype=float,
)
_BROWNS = np.array([[110, 85, 50], [140, 110, 70], [80, 60, 40], [170, 150, 110]], dtype=float)
_SKY = np.array([[200, 215, 230], [170, 195, 220], [235, 235, 240]], dtype=float)
_SHADOW = np.array([[15, 30, 15], [25, 35, 20]], dtype=float)


def _pick(rng: np.random.Generator, palette: np.ndarray, jitter: float) -> tuple[int, int, int]:
    colour = palette[rng.integers(len(palette))] + rng.normal(0.0, jitter, 3)
    colour = np.clip(colour, 0, 255)
    return int(colour[0]), int(colour[1]), int(colour[2])


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def _check_size(size) -> tuple[int, int]:
    if len(size) != 2 or not all(64 <= int(s) <= 4096 for s in size):
        raise ValueError(f"size: expected (height, width) in [64, 4096] px, got {size!r}")
    return int(size[0]), int(size[1])


def make_texture(kind: str, seed: int, size: tuple[int, int] = TEXTURE_SIZE) -> np.ndarray:
    """Draws a texture of `kind` (one of TEXTURE_KINDS); see the module docstring.

    Args:
        kind: "busy" or "shapes".
        seed: Seed of ``numpy.random.default_rng``; equal seeds give equal images.
        size: (height, width) in pixels, each in [64, 4096].

    Returns:
        Image, array of uint8, shape (height, width, 3), RGB.

    Raises:
        ValueError: If ``kind`` is unknown, ``seed`` is negative or ``size`` is out of range.
    """
    if kind == "busy":
        return make_busy_texture(seed, size)
    if kind == "shapes":
        return make_shapes_texture(seed, size)
    raise ValueError(f"kind: expected one of {TEXTURE_KINDS}, got {kind!r}")


def make_busy_texture(seed: int, size: tuple[int, int] = TEXTURE_SIZE) -> np.ndarray:
    """Draws a foliage-like busy texture (arguments and result as :func:`make_texture`)."""
    seed = _check_seed(seed)
    height, width = _check_size(size)
    rng = np.random.default_rng(seed)
    scale = min(height, width) / 640.0

    # Low-frequency base: a blurred mosaic of greens with a few sky and soil regions.
    coarse = np.zeros((8, 10, 3))
    for i in range(8):
        for j in range(10):
            u = rng.random()
            palette = _SKY if u < 0.12 else _BROWNS if u < 0.25 else _GREENS
            coarse[i, j] = _pick(rng, palette, 12.0)
    image = cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
    image = np.clip(image, 0, 255).astype(np.uint8)
    image = np.ascontiguousarray(image)

    # Posts and wires of the trellis: a few near-vertical and near-horizontal stripes.
    for _ in range(rng.integers(1, 3)):
        x = int(rng.uniform(0.05, 0.95) * width)
        w = int(rng.uniform(10, 30) * scale)
        lean = int(rng.uniform(-0.05, 0.05) * height)
        cv2.line(image, (x, 0), (x + lean, height), _pick(rng, _BROWNS, 10.0), w)
    for _ in range(rng.integers(1, 4)):
        y = int(rng.uniform(0.1, 0.9) * height)
        sag = int(rng.uniform(-0.03, 0.03) * height)
        pts = np.array([[0, y], [width // 2, y + sag], [width, y]], dtype=np.int32)
        cv2.polylines(image, [pts], False, (90, 90, 95), max(1, int(3 * scale)))

    # Leaves: many filled ellipses in greens (darker ones first, lighter on top), with veins.
    n_leaves = int(rng.integers(260, 380) * (height * width) / (640 * 768))
    for k in range(n_leaves):
        cx, cy = int(rng.uniform(0, width)), int(rng.uniform(0, height))
        a = int(rng.uniform(12, 55) * scale)
        b = int(a * rng.uniform(0.5, 0.95))
        angle = float(rng.uniform(0, 180))
        depth = k / max(n_leaves - 1, 1)
        colour = np.array(_pick(rng, _GREENS, 18.0), dtype=float) * (0.55 + 0.6 * depth)
        colour = tuple(int(c) for c in np.clip(colour, 0, 255))
        cv2.ellipse(image, (cx, cy), (a, b), angle, 0, 360, colour, -1, cv2.LINE_AA)
        if rng.random() < 0.5:
            vein = tuple(int(min(255, c * 1.25)) for c in colour)
            cv2.ellipse(image, (cx, cy), (a, 1), angle, 0, 360, vein, 1, cv2.LINE_AA)

    # Dark gaps between leaves and small bright specks (sun flecks).
    for _ in range(int(rng.integers(20, 40))):
        cx, cy = int(rng.uniform(0, width)), int(rng.uniform(0, height))
        r = int(rng.uniform(4, 14) * scale)
        cv2.circle(image, (cx, cy), r, _pick(rng, _SHADOW, 5.0), -1, cv2.LINE_AA)
    for _ in range(int(rng.integers(30, 60))):
        cx, cy = int(rng.uniform(0, width)), int(rng.uniform(0, height))
        r = max(1, int(rng.uniform(1, 5) * scale))
        cv2.circle(image, (cx, cy), r, _pick(rng, _SKY, 5.0), -1, cv2.LINE_AA)

    # A slight defocus: the background stands behind the vine plane.
    return cv2.GaussianBlur(image, (3, 3), 0)


def make_shapes_texture(seed: int, size: tuple[int, int] = TEXTURE_SIZE) -> np.ndarray:
    """Draws a distractor texture of random shapes (arguments and result as
    :func:`make_texture`)."""
    seed = _check_seed(seed)
    height, width = _check_size(size)
    rng = np.random.default_rng([0x53484150, seed])  # "SHAP": apart from the busy stream
    scale = min(height, width) / 640.0

    def colour() -> tuple[int, int, int]:
        return tuple(int(c) for c in rng.integers(0, 256, 3))

    # A gradient between two random colours, in a random direction.
    c0, c1 = np.array(colour(), dtype=float), np.array(colour(), dtype=float)
    angle = rng.uniform(0.0, 2.0 * np.pi)
    yy, xx = np.mgrid[0:height, 0:width]
    t = (np.cos(angle) * xx / width + np.sin(angle) * yy / height) * 0.5 + 0.5
    image = (c0 + (c1 - c0) * np.clip(t, 0.0, 1.0)[..., None]).astype(np.uint8)
    image = np.ascontiguousarray(image)

    for _ in range(int(rng.integers(2, 6))):  # stripes across the whole board
        y = int(rng.uniform(0, height))
        w = max(1, int(rng.uniform(5, 40) * scale))
        cv2.line(image, (0, y), (width, y + int(rng.uniform(-0.3, 0.3) * height)), colour(), w)
    for _ in range(int(rng.integers(40, 90))):
        cx, cy = int(rng.uniform(0, width)), int(rng.uniform(0, height))
        a, b = (max(1, int(rng.uniform(8, 90) * scale)) for _ in range(2))
        if rng.random() < 0.5:
            cv2.rectangle(image, (cx - a, cy - b), (cx + a, cy + b), colour(), -1)
        else:
            cv2.ellipse(image, (cx, cy), (a, b), float(rng.uniform(0, 180)), 0, 360, colour(), -1)
    for _ in range(int(rng.integers(10, 30))):  # thin lines, like wires and stalks
        p0 = (int(rng.uniform(0, width)), int(rng.uniform(0, height)))
        p1 = (int(rng.uniform(0, width)), int(rng.uniform(0, height)))
        cv2.line(image, p0, p1, colour(), max(1, int(rng.uniform(1, 6) * scale)), cv2.LINE_AA)
    return cv2.GaussianBlur(image, (3, 3), 0)


def write_texture(
    seed: int, path: str | os.PathLike, size: tuple[int, int] = TEXTURE_SIZE, kind: str = "busy"
):
    """Writes :func:`make_texture` ``(kind, seed, size)`` as a PNG file.

    Args:
        seed: Texture seed.
        path: Output PNG path; parent folders are created.
        size: (height, width) in pixels.
        kind: one of TEXTURE_KINDS.

    Returns:
        The written path, as an absolute :class:`pathlib.Path`.
    """
    path = Path(path).resolve()
    if path.suffix.lower() != ".png":
        raise ValueError(f"path: expected a .png file, got {str(path)!r}")
    image = make_texture(kind, seed, size)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.png")
    if not cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise ValueError(f"path: could not write {str(path)!r}")
    os.replace(tmp, path)
    return path


def committed_texture_path(index: int) -> Path:
    """Path of the committed texture ``models/textures/busy_<index>.png``.

    Raises:
        ValueError: If ``index`` is not one of :data:`COMMITTED_TEXTURE_SEEDS`.
    """
    if index not in COMMITTED_TEXTURE_SEEDS:
        raise ValueError(f"index: expected one of {COMMITTED_TEXTURE_SEEDS}, got {index!r}")
    return TEXTURES_DIR / f"busy_{index}.png"


def default_texture_cache_dir() -> Path:
    """``$RGB2DMP_CACHE/textures``, or ``~/.cache/rgb2dmp/textures`` without the variable."""
    root = os.environ.get("RGB2DMP_CACHE", str(Path.home() / ".cache" / "rgb2dmp"))
    return Path(root) / "textures"


def texture_path(seed: int, cache_dir: str | os.PathLike | None = None, kind: str = "busy") -> Path:
    """Path of the texture of ``kind`` and ``seed``, generating it into a cache folder if needed.

    Busy seeds in :data:`COMMITTED_TEXTURE_SEEDS` resolve to the committed PNGs (when no
    ``cache_dir`` is given); any other is written once to ``cache_dir/<kind>_<seed>.png``.

    Args:
        seed: Texture seed (non-negative).
        cache_dir: Folder for generated textures; default :func:`default_texture_cache_dir`.
        kind: one of TEXTURE_KINDS.

    Returns:
        Absolute path of an existing PNG.
    """
    seed = _check_seed(seed)
    if kind not in TEXTURE_KINDS:
        raise ValueError(f"kind: expected one of {TEXTURE_KINDS}, got {kind!r}")
    if cache_dir is None and kind == "busy" and seed in COMMITTED_TEXTURE_SEEDS:
        path = committed_texture_path(int(seed))
        if path.exists():
            return path
    if cache_dir is None:
        cache_dir = default_texture_cache_dir()
    path = Path(cache_dir).resolve() / f"{kind}_{seed}.png"
    if not path.exists():
        write_texture(seed, path, kind=kind)
    return path


def _read_photo(path: Path) -> tuple[bytes, np.ndarray] | None:
    """(file bytes, BGR uint8 image of shape (H, W, 3)) of a usable photograph; None where the
    file cannot be read, OpenCV cannot decode it or a side is under MIN_PHOTO_SIDE_PX."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None or min(image.shape[:2]) < MIN_PHOTO_SIDE_PX:
        return None
    return data, image


@functools.lru_cache(maxsize=8)
def _usable_names(folder: str, listing: tuple[tuple[str, int, int], ...]) -> tuple[str, ...]:
    """The names of the usable photographs of `folder` among `listing` ((name, bytes, mtime in
    ns) of its files): cached by the listing, so a process decodes an unchanged folder once."""
    return tuple(
        name
        for name, _, _ in listing
        if name.lower().endswith(PHOTO_SUFFIXES) and _read_photo(Path(folder, name)) is not None
    )


def photo_files(
    folder: str | os.PathLike, option: str = "--background-images"
) -> tuple[list[Path], list[str]]:
    """The usable photographs of `folder` (see the module docstring) and the files it skips.

    Args:
        folder: A folder; its subfolders and hidden files (names starting with ".") are ignored.
        option: What the folder was given as, for the messages.

    Returns:
        (usable, skipped): the photographs' paths sorted by file name, at least one; the names
        of the folder's other files, sorted.

    Raises:
        InputError: naming `option`, where `folder` is not a readable folder or holds no usable
            photograph.
    """
    root = Path(folder)
    expected = f"PNG or JPEG photographs that OpenCV reads, at least {MIN_PHOTO_SIDE_PX} px a side"
    try:
        files = sorted(
            (entry for entry in root.iterdir() if entry.is_file() and entry.name[0] != "."),
            key=lambda entry: entry.name,
        )
        listing = tuple((f.name, f.stat().st_size, f.stat().st_mtime_ns) for f in files)
    except OSError as error:
        reason = "is not a folder" if not root.is_dir() else f"cannot be read ({error.strerror})"
        raise InputError(f"{option} {folder} {reason}; give a folder of {expected}") from None
    usable = _usable_names(str(root.resolve()), listing)
    if not usable:
        raise InputError(
            f"{option} {folder} holds no usable photograph among its {len(files)} file(s); "
            f"give a folder of {expected}"
        )
    skipped = [f.name for f in files if f.name not in usable]
    return [root / name for name in usable], skipped


def pick_photo(folder: str | os.PathLike, seed: int, option: str = "--background-images") -> Path:
    """The photograph of scene `seed`: one of `photo_files` (folder), drawn from
    ``numpy.random.default_rng`` on a stream of the seed apart from the scene's own draws.

    Raises:
        InputError: as `photo_files`; ValueError: a negative seed.
    """
    seed = _check_seed(seed)
    usable, _ = photo_files(folder, option)
    return usable[int(np.random.default_rng([_PHOTO_STREAM, seed]).integers(len(usable)))]


def photo_texture(image: np.ndarray, size: tuple[int, int] = TEXTURE_SIZE) -> np.ndarray:
    """`image` (H, W, channels) centre-cropped to the aspect of `size` ((height, width) px)
    and resized to it; the channels stay as given."""
    height, width = _check_size(size)
    h, w = image.shape[:2]
    crop_w, crop_h = min(w, round(h * width / height)), min(h, round(w * height / width))
    top, left = (h - crop_h) // 2, (w - crop_w) // 2
    crop = image[top : top + crop_h, left : left + crop_w]
    interpolation = cv2.INTER_AREA if crop_w > width else cv2.INTER_CUBIC
    return cv2.resize(crop, (width, height), interpolation=interpolation)


def photo_texture_path(
    source: str | os.PathLike, cache_dir: str | os.PathLike | None = None
) -> Path:
    """Path of the backboard texture of photograph `source` (`photo_texture` at TEXTURE_SIZE),
    written atomically into the cache folder if it is not there yet.

    The name ``photo_<content sha256, 32 hex>_<bytes>_<width>x<height>.png`` is a function of
    the photograph's bytes, so another photograph never takes an existing texture's name.

    Args:
        source: A photograph that `photo_files` lists.
        cache_dir: Folder for the textures; default :func:`default_texture_cache_dir`.

    Returns:
        Absolute path of an existing PNG.

    Raises:
        InputError: `source` is no longer a usable photograph.
    """
    read = _read_photo(Path(source))
    if read is None:
        raise InputError(
            f"photograph {source} cannot be read as a PNG or JPEG of at least "
            f"{MIN_PHOTO_SIDE_PX} px a side"
        )
    data, image = read
    height, width = TEXTURE_SIZE
    cache = Path(default_texture_cache_dir() if cache_dir is None else cache_dir).resolve()
    digest = hashlib.sha256(data).hexdigest()[:32]
    path = cache / f"photo_{digest}_{len(data)}_{width}x{height}.png"
    if not path.exists():
        encoded = cv2.imencode(".png", photo_texture(image))[1].tobytes()
        cache.mkdir(parents=True, exist_ok=True)
        write_atomic(path, lambda tmp: tmp.write_bytes(encoded))
    return path


if __name__ == "__main__":
    for s in COMMITTED_TEXTURE_SEEDS:
        print(write_texture(s, committed_texture_path(s)))
