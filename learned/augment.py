"""Online, seeded augmentation that keeps an image and the path drawn on it consistent.

Geometric transforms (horizontal flip, rotation and scale about the image centre, translation,
perspective) are composed into one 3x3 homography H mapping source pixels to augmented pixels
(x right, y down, pixel centres at integers, the convention of ``learned/preprocess.py``). The
image is warped by H (composed with the network's centre crop + resize when an output size is
given: one ``cv2.warpPerspective``) and the path's points are mapped by the same H, so the path
stays on what it was drawn on. A draw that puts the path's start outside the image (outside the
network's centre crop when an output size is given) is redrawn.
Photometric transforms (colour jitter, Gaussian noise) then act on the (small) output image.

A grasp path (x, y, yaw: `rgb2dmp.system.samples`) keeps its yaw, the direction of the
approach axis in the image, pointing the same way on the warped image: the direction is mapped
by H's Jacobian at its point, so a horizontal flip maps yaw to pi - yaw, a rotation by theta
(x towards y: clockwise on screen, y being down) adds theta, and scale and translation leave it
(`map_yaw`). The target's mask is warped with the image, by nearest neighbour, and the draw
keeps a pixel of the target, not the path's start, in view (the grasp input is built from it).

Defaults are the paper's (its authors' released settings); see ``AugmentationConfig``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from rgb2dmp.learned.grasp_input import target_point, warp_target
from rgb2dmp.learned.preprocess import apply_to_points, center_crop_resize_matrix
from rgb2dmp.system.sample_kinds import check_target_mask

__all__ = ["AugmentationConfig", "Augmentation", "map_yaw"]

_BORDERS = {
    "constant": cv2.BORDER_CONSTANT,
    "replicate": cv2.BORDER_REPLICATE,
    "reflect": cv2.BORDER_REFLECT_101,
}
# ITU-R 601 luma, as torchvision's rgb_to_grayscale.
_LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)


def _check_range(name: str, value, lo_min: float, allow_equal: bool = True) -> tuple:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high); got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < lo_min or hi < lo:
        raise ValueError(f"{name} must satisfy {lo_min} <= low <= high; got {value!r}")
    return lo, hi


def _check_probability(name: str, p: float) -> None:
    if not (0.0 <= float(p) <= 1.0):
        raise ValueError(f"{name} must be a probability in [0, 1]; got {p!r}")


def _check_nonnegative(name: str, v: float) -> None:
    if not (math.isfinite(float(v)) and float(v) >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0; got {v!r}")


@dataclass(frozen=True)
class AugmentationConfig:
    """Ranges of the random transforms; defaults are the paper's.

    Attributes:
        brightness: multiplicative brightness factor range.
        contrast: contrast factor range (blend with the mean grey level).
        saturation: saturation factor range (blend with the grey image).
        hue: hue shift in [-hue, hue], fraction of the hue circle (<= 0.5).
        noise_std: standard deviation of additive Gaussian noise on a [0, 1] image.
        noise_p: probability of adding noise.
        flip_p: probability of a horizontal flip.
        perspective_scale: distortion scale d in [0, 1]: each image corner moves inwards by up
            to d / 2 of the image width (x) and height (y).
        perspective_p: probability of a perspective distortion.
        rotation_deg: rotation about the image centre in [-rotation_deg, rotation_deg] degrees.
        translate_x_px: translation range in x (pixels, +-) for a single-target scene.
        translate_x_multi_px: translation range in x (+-) when several targets are in view, so
            that the target stays the one nearest the image centre.
        translate_y_px: translation range in y (pixels, +-).
        scale: isotropic scale factor range about the image centre.
        border: how pixels from outside the source are filled: "constant" (``fill``, as
            torchvision's default), "replicate" or "reflect".
        fill: grey level (0-255) of the "constant" border.
        max_redraws: geometric draws tried before giving up on keeping the path's start in the
            image; then the identity is used (the start of a valid sample is in the image).
    """

    brightness: tuple[float, float] = (0.75, 1.65)
    contrast: tuple[float, float] = (0.8, 1.3)
    saturation: tuple[float, float] = (0.6, 1.5)
    hue: float = 0.06
    noise_std: float = 0.2
    noise_p: float = 0.4
    flip_p: float = 0.5
    perspective_scale: float = 0.5
    perspective_p: float = 0.5
    rotation_deg: float = 10.0
    translate_x_px: float = 150.0
    translate_x_multi_px: float = 20.0
    translate_y_px: float = 60.0
    scale: tuple[float, float] = (0.9, 1.2)
    border: str = "constant"
    fill: int = 0
    max_redraws: int = 100

    def __post_init__(self):
        for name in ("brightness", "contrast", "saturation", "scale"):
            lo_min = 1e-6 if name == "scale" else 0.0
            object.__setattr__(self, name, _check_range(name, getattr(self, name), lo_min))
        if not (0.0 <= float(self.hue) <= 0.5):
            raise ValueError(f"hue must be in [0, 0.5]; got {self.hue!r}")
        for name in ("noise_p", "flip_p", "perspective_p"):
            _check_probability(name, getattr(self, name))
        if not (0.0 <= float(self.perspective_scale) <= 1.0):
            raise ValueError(f"perspective_scale must be in [0, 1]; got {self.perspective_scale!r}")
        for name in (
            "noise_std",
            "rotation_deg",
            "translate_x_px",
            "translate_x_multi_px",
            "translate_y_px",
        ):
            _check_nonnegative(name, getattr(self, name))
        if self.border not in _BORDERS:
            raise ValueError(f"border must be one of {sorted(_BORDERS)}; got {self.border!r}")
        if int(self.fill) != self.fill or not 0 <= self.fill <= 255:
            raise ValueError(f"fill must be an integer grey level in [0, 255]; got {self.fill!r}")
        if int(self.max_redraws) != self.max_redraws or self.max_redraws < 1:
            raise ValueError(f"max_redraws must be an integer >= 1; got {self.max_redraws!r}")

    @classmethod
    def identity(cls, **changes) -> AugmentationConfig:
        """A config that changes nothing, with ``changes`` applied (to enable single transforms)."""
        off = cls(
            brightness=(1.0, 1.0),
            contrast=(1.0, 1.0),
            saturation=(1.0, 1.0),
            hue=0.0,
            noise_p=0.0,
            flip_p=0.0,
            perspective_p=0.0,
            rotation_deg=0.0,
            translate_x_px=0.0,
            translate_x_multi_px=0.0,
            translate_y_px=0.0,
            scale=(1.0, 1.0),
        )
        return dataclasses.replace(off, **changes)

    @property
    def photometric(self) -> bool:
        """True if any photometric transform can change the image."""
        return (
            self.brightness != (1.0, 1.0)
            or self.contrast != (1.0, 1.0)
            or self.saturation != (1.0, 1.0)
            or self.hue > 0.0
            or (self.noise_p > 0.0 and self.noise_std > 0.0)
        )


def _about_centre(a: np.ndarray, height: int, width: int) -> np.ndarray:
    """Conjugates a linear 2x2 map by a translation to the image centre, returns 3x3."""
    c = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    m = np.eye(3)
    m[:2, :2] = a
    m[:2, 2] = c - a @ c
    return m


def map_yaw(matrix: np.ndarray, points_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Image directions under a homography: the yaw at each point after the map.

    The direction (cos yaw, sin yaw) at point p goes to J(p) (cos yaw, sin yaw), J the map's
    Jacobian at p. The result keeps the branch of the exact formula (pi - yaw where J reverses
    orientation, as a flip, else yaw) and adds the small turn the map gives on top (a
    rotation's theta, a perspective's skew), so a continuous yaw stays continuous.

    Args:
        matrix: 3x3, source pixels -> output pixels.
        points_xy: where each direction sits, source pixels, shape (N, 2).
        yaw: rad, shape (N,), from image +x towards image +y.

    Returns:
        The yaw in the output image, rad, shape (N,).
    """
    m = np.asarray(matrix, dtype=float)
    p = np.asarray(points_xy, dtype=float)
    yaw = np.asarray(yaw, dtype=float)
    w = p @ m[2, :2] + m[2, 2]
    q = apply_to_points(m, p)
    # J = (A - q v^T) / w with A = m[:2, :2], v = m[2, :2].
    jac = (m[None, :2, :2] - q[:, :, None] * m[None, None, 2, :2]) / w[:, None, None]
    d = np.einsum("nij,nj->ni", jac, np.stack([np.cos(yaw), np.sin(yaw)], axis=1))
    base = np.where(np.linalg.det(jac) < 0.0, math.pi - yaw, yaw)
    turn = np.arctan2(d[:, 1], d[:, 0]) - base
    return base + (turn + math.pi) % (2.0 * math.pi) - math.pi


class Augmentation:
    """Random geometric + photometric augmentation of an image and its path.

    Args:
        config: the ranges; default the paper's.

    Randomness comes only from the ``numpy.random.Generator`` passed to each call.
    """

    def __init__(self, config: AugmentationConfig | None = None):
        if config is None:
            config = AugmentationConfig()
        if not isinstance(config, AugmentationConfig):
            raise ValueError(f"config must be an AugmentationConfig; got {type(config).__name__}")
        self.config = config

    def _draw_matrix(self, rng: np.random.Generator, height: int, width: int, multi: bool):
        cfg = self.config
        m = np.eye(3)
        if rng.random() < cfg.flip_p:
            m = np.array([[-1.0, 0.0, width - 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        angle = math.radians(rng.uniform(-cfg.rotation_deg, cfg.rotation_deg))
        scale = rng.uniform(*cfg.scale)
        c, s = math.cos(angle), math.sin(angle)
        m = _about_centre(scale * np.array([[c, -s], [s, c]]), height, width) @ m
        tx_max = cfg.translate_x_multi_px if multi else cfg.translate_x_px
        t = np.eye(3)
        t[0, 2] = rng.uniform(-tx_max, tx_max)
        t[1, 2] = rng.uniform(-cfg.translate_y_px, cfg.translate_y_px)
        m = t @ m
        if rng.random() < cfg.perspective_p:
            d = cfg.perspective_scale
            corners = np.array(
                [[0, 0], [width - 1, 0], [width - 1, height - 1], [0, height - 1]], np.float32
            )
            # Each corner moves inwards by up to d/2 of the side, as torchvision's
            # RandomPerspective(distortion_scale=d).
            inward = rng.uniform(0.0, 1.0, (4, 2)) * [d * width / 2.0, d * height / 2.0]
            sign = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
            moved = (corners + sign * inward).astype(np.float32)
            m = cv2.getPerspectiveTransform(corners, moved).astype(float) @ m
        return m

    def sample_matrix(
        self,
        rng: np.random.Generator,
        height: int,
        width: int,
        multi_target: bool,
        start_xy=None,
        visible_xyxy=None,
    ) -> np.ndarray:
        """Draws the composed geometric transform.

        H = perspective @ translation @ (rotation * scale about the centre) @ flip.

        Args:
            rng: source of randomness.
            height, width: image size in pixels.
            multi_target: several targets in view (the smaller x translation range).
            start_xy: the point (x, y) in pixels to keep in view (the path's start; a pixel of
                the target for a grasp sample); if given, a draw mapping it outside the visible
                region is redrawn (up to ``max_redraws`` times, then the identity is returned).
            visible_xyxy: the visible region (x_min, y_min, x_max, y_max) in pixels of the
                augmented image; default the whole image [0, width - 1] x [0, height - 1].

        Returns:
            H, shape (3, 3): source pixel -> augmented pixel, same image size.
        """
        if int(height) <= 0 or int(width) <= 0:
            raise ValueError(f"height and width must be > 0; got {height}, {width}")
        start = None if start_xy is None else np.asarray(start_xy, dtype=float).reshape(1, 2)
        if visible_xyxy is None:
            visible_xyxy = (0.0, 0.0, width - 1.0, height - 1.0)
        x_min, y_min, x_max, y_max = (float(v) for v in visible_xyxy)
        for _ in range(self.config.max_redraws):
            m = self._draw_matrix(rng, int(height), int(width), bool(multi_target))
            if start is None:
                return m
            x, y = apply_to_points(m, start)[0]
            if x_min <= x <= x_max and y_min <= y <= y_max:
                return m
        return np.eye(3)

    def photometric(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Colour jitter (in random order, as torchvision's ColorJitter) then Gaussian noise.

        Args:
            image: RGB, uint8, shape (H, W, 3).
            rng: source of randomness.

        Returns:
            RGB, uint8, same shape.
        """
        cfg = self.config
        if not cfg.photometric:
            return image
        factors = {
            "brightness": rng.uniform(*cfg.brightness),
            "contrast": rng.uniform(*cfg.contrast),
            "saturation": rng.uniform(*cfg.saturation),
            "hue": rng.uniform(-cfg.hue, cfg.hue),
        }
        order = rng.permutation(4)
        add_noise = rng.random() < cfg.noise_p
        x = image.astype(np.float32) * np.float32(1.0 / 255.0)
        for k in order:
            name = ("brightness", "contrast", "saturation", "hue")[k]
            f = np.float32(factors[name])
            if name == "brightness" and f != 1.0:
                x *= f
            elif name == "contrast" and f != 1.0:
                mean = float((x @ _LUMA).mean())
                x *= f
                x += (1.0 - f) * mean
            elif name == "saturation" and f != 1.0:
                grey = (x @ _LUMA)[:, :, None]
                x *= f
                x += (1.0 - f) * grey
            elif name == "hue" and f != 0.0:
                hsv = cv2.cvtColor(x, cv2.COLOR_RGB2HSV)  # float32: H in degrees [0, 360)
                h = hsv[:, :, 0]
                h += 360.0 * f
                h %= 360.0
                x = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
            np.clip(x, 0.0, 1.0, out=x)
        if add_noise and cfg.noise_std > 0.0:
            x += np.float32(cfg.noise_std) * rng.standard_normal(x.shape, dtype=np.float32)
            np.clip(x, 0.0, 1.0, out=x)
        x *= 255.0
        x += 0.5
        return x.astype(np.uint8)

    def __call__(
        self,
        image: np.ndarray,
        path_px,
        rng: np.random.Generator,
        *,
        multi_target: bool,
        output_size: int | None = None,
        return_matrix: bool = False,
        mask: np.ndarray | None = None,
    ) -> tuple[np.ndarray, ...]:
        """Augments an image and the path drawn on it (and the target's mask).

        Args:
            image: RGB, uint8, shape (H, W, 3) (640 x 480 in the datasets).
            path_px: path in pixels of ``image``, shape (N, 2), or (N, 3) with the yaw (rad)
                last (see the module docstring).
            rng: source of randomness (``numpy.random.default_rng(...)``).
            multi_target: several targets in view (see ``AugmentationConfig``).
            output_size: if given, the augmented image is also centre-cropped by its short side
                and resized to (output_size, output_size), in the same warp, and the path's
                start is kept inside that crop (else inside the whole image).
            return_matrix: also return the geometric transform H (3 x 3, source pixels ->
                augmented pixels at the original size).
            mask: the target's mask, shape (H, W), nonzero = target, not empty: warped with the
                image (nearest neighbour, outside the source not target), and a pixel of it
                (`target_point`) kept in view instead of the path's start.

        Returns:
            (image_out, path_out[, mask_out][, H]): image_out RGB uint8, shape (H, W, 3) or
            (S, S, 3); path_out shape (N, 2) or (N, 3), pixels of the augmented image at the
            ORIGINAL size (H, W), whatever ``output_size`` (the network's targets are
            normalised by W and H), and the yaw in it; mask_out bool, the size of image_out.
        """
        image = np.asarray(image)
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(
                f"image must be uint8 RGB with shape (H, W, 3); got {image.dtype} {image.shape}"
            )
        path = np.asarray(path_px, dtype=float)
        if path.ndim != 2 or path.shape[1] not in (2, 3) or len(path) < 1:
            raise ValueError(f"path_px must have shape (N, 2) or (N, 3); got {path.shape}")
        h, w = image.shape[:2]
        keep = path[0, :2]
        if mask is not None:
            mask = check_target_mask(mask, (h, w))
            keep = target_point(mask)
        if output_size is None:
            visible = None
        else:
            if int(output_size) != output_size or output_size < 1:
                raise ValueError(f"output_size must be an integer >= 1; got {output_size!r}")
            # The centre crop (by the short side) is what the network sees.
            side = min(h, w)
            x0, y0 = (w - side) / 2.0, (h - side) / 2.0
            visible = (x0, y0, x0 + side - 1.0, y0 + side - 1.0)
        m = self.sample_matrix(rng, h, w, multi_target, start_xy=keep, visible_xyxy=visible)
        path_out = apply_to_points(m, path[:, :2])
        if path.shape[1] == 3:
            path_out = np.c_[path_out, map_yaw(m, path[:, :2], path[:, 2])]
        if output_size is None:
            warp_m, size = m, (w, h)
        else:
            warp_m = center_crop_resize_matrix(h, w, int(output_size)) @ m
            size = (int(output_size), int(output_size))
        fill = (self.config.fill,) * 3
        out = cv2.warpPerspective(
            image,
            warp_m,
            size,
            flags=cv2.INTER_LINEAR,
            borderMode=_BORDERS[self.config.border],
            borderValue=fill,
        )
        out = self.photometric(out, rng)
        masks = () if mask is None else (warp_target(mask, warp_m, size),)
        return (out, path_out, *masks) + ((m,) if return_matrix else ())
