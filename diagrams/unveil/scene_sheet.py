"""Real unveil images beside renders of simulated vine scenes, and how alike the two sets look.

The real set was taken from the default viewpoint (0.68 m, straight on), so each scene is
rendered there: the station built for the scene's `unveil_scenario`, its camera image taken
from a fresh context at t = 0 with both arms at their start positions (`RenderUnveilScene`).

The likeness measures are crude per-image statistics, computed on the full 640 x 480 images
(`image_stats`), summarised per set as mean and sample standard deviation (`set_summary`):

* green_fraction: pixels in the leaf-green HSV band (hue 60-180 deg, saturation >= 0.25,
  value >= 0.12); the real leaves lie near 70 deg, the real grapes near 52 deg (outside).
* white_fraction: near-white pixels (saturation <= 0.15, value >= 0.70).
* green_hue_deg, green_saturation, green_value: the mean HSV of the green pixels (hue in
  degrees, saturation and value in [0, 1]); undefined for an image without green pixels.
* edge_density: the fraction of pixels on Canny edges (thresholds 100, 200 on the grey image).
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.diagrams.episodes.policy_wiring import rgb_array
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import IMAGE_FILE

__all__ = [
    "MAX_SIDE_IMAGES",
    "STAT_DEFINITIONS",
    "STAT_NAMES",
    "TILE_WH",
    "RenderUnveilScene",
    "image_stats",
    "likeness_rows",
    "read_rgb",
    "real_images",
    "scene_sheet",
    "set_summary",
    "side_columns",
]

TILE_WH = (320, 240)
"""(width, height) of a sheet's tile (pixels): half a 640 x 480 image."""

MAX_SIDE_IMAGES = 24
"""The most images a side of a sheet holds (each render builds a station, ~1 s and ~50 MB)."""

STAT_NAMES = (
    "green_fraction",
    "white_fraction",
    "green_hue_deg",
    "green_saturation",
    "green_value",
    "edge_density",
)
"""The per-image statistics of `image_stats`, in the order of the likeness table."""

GREEN_HUE_DEG = (60.0, 180.0)
GREEN_MIN_SATURATION = 0.25
GREEN_MIN_VALUE = 0.12
WHITE_MAX_SATURATION = 0.15
WHITE_MIN_VALUE = 0.70
CANNY_THRESHOLDS = (100, 200)

STAT_DEFINITIONS = {
    "green": {
        "hue_deg": list(GREEN_HUE_DEG),
        "min_saturation": GREEN_MIN_SATURATION,
        "min_value": GREEN_MIN_VALUE,
    },
    "white": {"max_saturation": WHITE_MAX_SATURATION, "min_value": WHITE_MIN_VALUE},
    "canny_thresholds": list(CANNY_THRESHOLDS),
}
"""The bands and thresholds of `image_stats` (hue in degrees, saturation and value in [0, 1]),
JSON-ready."""

_HEADER_H = 28
_GAP_W = 16
_ROW_H = 20
_FONT = cv2.FONT_HERSHEY_SIMPLEX
_TABLE_NAME_W = 150


def read_rgb(path: Path) -> np.ndarray:
    """The 640 x 480 8-bit colour image at `path`, RGB uint8 of shape (480, 640, 3).

    Raises:
        InputError: missing, unreadable, or not an 8-bit 3-channel 640 x 480 image.
    """
    bgr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if Path(path).is_file() else None
    if bgr is None:
        raise InputError(f"{path}: missing or not a readable image")
    h, w = IMAGE_SIZE_HW
    if bgr.dtype != np.uint8 or bgr.shape != (h, w, 3):
        raise InputError(
            f"{path}: expected an 8-bit 3-channel {w}x{h} image; got dtype {bgr.dtype}, "
            f"shape {bgr.shape}"
        )
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def real_images(
    root: Path, split: str, count: int, seed: int | None = None
) -> list[tuple[str, np.ndarray]]:
    """(folder name, RGB image) of `count` samples of ``root/split``: the first by name, or
    with `seed` a seeded choice (listed by name).

    Raises:
        InputError: a missing folder or split, fewer than `count` samples, or a sample whose
            ``rgb.png`` `read_rgb` refuses.
    """
    dirs = list_samples(root, split)
    if count > len(dirs):
        raise InputError(
            f"--count {count}: {Path(root) / split} holds {len(dirs)} sample folder(s)"
        )
    if seed is None:
        picked = dirs[:count]
    else:
        chosen = np.random.default_rng(seed).choice(len(dirs), size=count, replace=False)
        picked = [dirs[i] for i in sorted(chosen)]
    return [(d.name, read_rgb(d / IMAGE_FILE)) for d in picked]


def RenderUnveilScene(scenario: Scenario) -> np.ndarray:
    """The station camera's image of `scenario` at t = 0, arms at their start positions; RGB
    uint8 of shape (480, 640, 3)."""
    station = MakeStation(scenario)
    context = station.CreateContext()
    return rgb_array(station.diagram.GetOutputPort("camera.rgb_image").Eval(context))


def image_stats(rgb: np.ndarray) -> dict[str, float | None]:
    """The statistics of STAT_NAMES of one RGB uint8 image (see the module docstring); the
    green pixels' mean HSV is None where the image has no green pixel. Edge density depends
    on the resolution: compare images of one size."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV).reshape(-1, 3).astype(np.float64)
    hue_deg, saturation, value = hsv[:, 0] * 2.0, hsv[:, 1] / 255.0, hsv[:, 2] / 255.0
    green = (
        (hue_deg >= GREEN_HUE_DEG[0])
        & (hue_deg <= GREEN_HUE_DEG[1])
        & (saturation >= GREEN_MIN_SATURATION)
        & (value >= GREEN_MIN_VALUE)
    )
    white = (saturation <= WHITE_MAX_SATURATION) & (value >= WHITE_MIN_VALUE)
    edges = cv2.Canny(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), *CANNY_THRESHOLDS)
    any_green = bool(green.any())
    return {
        "green_fraction": float(green.mean()),
        "white_fraction": float(white.mean()),
        "green_hue_deg": float(hue_deg[green].mean()) if any_green else None,
        "green_saturation": float(saturation[green].mean()) if any_green else None,
        "green_value": float(value[green].mean()) if any_green else None,
        "edge_density": float(np.count_nonzero(edges) / edges.size),
    }


def set_summary(stats: list[dict[str, float | None]]) -> dict[str, dict]:
    """Per statistic of STAT_NAMES: ``{"mean", "sd", "n"}`` over the images where it is
    defined (sd: sample standard deviation, None below 2 images; mean None at 0)."""
    summary = {}
    for name in STAT_NAMES:
        values = np.array([s[name] for s in stats if s[name] is not None], dtype=np.float64)
        summary[name] = {
            "mean": float(values.mean()) if values.size else None,
            "sd": float(values.std(ddof=1)) if values.size >= 2 else None,
            "n": int(values.size),
        }
    return summary


def _mean_sd(name: str, entry: dict) -> str:
    if entry["mean"] is None:
        return "-"
    digits = 1 if name == "green_hue_deg" else 3
    sd = "-" if entry["sd"] is None else f"{entry['sd']:.{digits}f}"
    return f"{entry['mean']:.{digits}f} +- {sd} (n {entry['n']})"


def likeness_rows(real: dict[str, dict], sim: dict[str, dict]) -> list[tuple[str, str, str]]:
    """The likeness table of two `set_summary` results: a header row, then (statistic, real
    mean +- sd (n), sim mean +- sd (n)) per statistic."""
    return [("statistic", "real", "sim")] + [
        (name, _mean_sd(name, real[name]), _mean_sd(name, sim[name])) for name in STAT_NAMES
    ]


def _put_text(image: np.ndarray, text: str, x: int, y: int, width: int, scale: float, rgb) -> None:
    """Draws `text` with its baseline's left end at (x, y), at `scale` or smaller so that it
    fits in `width` pixels."""
    text_w = cv2.getTextSize(text, _FONT, scale, 1)[0][0]
    scale *= min(1.0, width / max(text_w, 1))
    cv2.putText(image, text, (x, y), _FONT, scale, rgb, 1, cv2.LINE_AA)


def _tile(rgb: np.ndarray, label: str) -> np.ndarray:
    """`rgb` shrunk to TILE_WH with `label` on a black strip at its top."""
    tile = cv2.resize(rgb, TILE_WH, interpolation=cv2.INTER_AREA)
    cv2.rectangle(tile, (0, 0), (TILE_WH[0], 16), (0, 0, 0), -1)
    _put_text(tile, label, 3, 12, TILE_WH[0] - 6, 0.4, (255, 255, 255))
    return tile


def side_columns(n: int) -> int:
    """Tile columns of each half of a sheet of up to `n` images a side (>= 1)."""
    return max(1, round(math.sqrt(n / 2)))


def scene_sheet(
    real: list[tuple[str, np.ndarray]],
    sim: list[tuple[str, np.ndarray]],
    titles: tuple[str, str],
    table: list[tuple[str, str, str]],
) -> np.ndarray:
    """The sheet: real tiles in the left half, sim tiles in the right, the likeness table
    below.

    Each half holds `side_columns` columns of TILE_WH tiles filled row by row under its title,
    the halves `_GAP_W` px apart; the table takes one `_ROW_H` row per entry. The sheet is
    ``2 c W + gap`` wide and ``header + rows H + (len(table) + 1) row_h`` high.

    Args:
        real, sim: (label, RGB uint8 image) per tile; neither list empty.
        titles: the left and the right half's titles.
        table: rows of three cells (`likeness_rows`).

    Returns:
        The RGB sheet, uint8.

    Raises:
        ValueError: an empty side.
    """
    if not real or not sim:
        raise ValueError("real and sim must each hold at least one image")
    tile_w, tile_h = TILE_WH
    columns = side_columns(max(len(real), len(sim)))
    rows = math.ceil(max(len(real), len(sim)) / columns)
    half_w = columns * tile_w
    grid_h = _HEADER_H + rows * tile_h
    sheet = np.full((grid_h + (len(table) + 1) * _ROW_H, 2 * half_w + _GAP_W, 3), 255, np.uint8)
    for side, (images, title) in enumerate(zip((real, sim), titles, strict=True)):
        x_half = side * (half_w + _GAP_W)
        _put_text(sheet, title, x_half + 4, 20, half_w - 8, 0.55, (0, 0, 0))
        for k, (label, rgb) in enumerate(images):
            r, c = divmod(k, columns)
            y0, x0 = _HEADER_H + r * tile_h, x_half + c * tile_w
            sheet[y0 : y0 + tile_h, x0 : x0 + tile_w] = _tile(rgb, label)
    for k, row in enumerate(table):
        y = grid_h + (k + 1) * _ROW_H
        cells_x = (8, 8 + _TABLE_NAME_W, half_w + _GAP_W + 4)
        cells_w = (_TABLE_NAME_W - 4, half_w + _GAP_W - _TABLE_NAME_W - 16, half_w - 8)
        for cell, x, w in zip(row, cells_x, cells_w, strict=True):
            _put_text(sheet, cell, x, y, w, 0.45, (0, 0, 0))
    return sheet
