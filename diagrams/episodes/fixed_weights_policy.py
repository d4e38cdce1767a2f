"""Policy plug-ins of the unveil and grasp diagrams besides the networks: fixed weights (the
demonstrators').

A *policy* is any LeafSystem with an abstract input port "color_image" (ImageRgba8U, the
camera image latched at capture time) and a vector output port "weights" of size n * K: the
DMP weights W (row-major, row 0 = x / width, row 1 = y / height; the grasp's n = 3 adds row 2
= the gripper's image yaw / (2 pi), `rgb2dmp.system.grasp_geometry`) of the path
y_s(s) = W phi(s) in normalised image coordinates (origin top-left, y down). The learned
perception systems (`rgb2dmp.learned.perception`) have the same ports.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from rgb2dmp.system.dmp_path import DEFAULT_KERNEL_WIDTH_FACTOR, check_weights, fit_weights

__all__ = ["FixedWeightsPolicy", "weights_from_pixel_path"]


def weights_from_pixel_path(
    path_px,
    image_size_wh: tuple[int, int] = (640, 480),
    n_kernels: int = 10,
    kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
) -> np.ndarray:
    """Least-squares DMP weights of a pixel path, in normalised image coordinates.

    Args:
        path_px: the path in pixels (x right, y down), shape (N, 2), N >= 2, at equally spaced
            phases s in [0, 1]; shape (N, 3) for a grasp path, column 2 the gripper's image yaw
            (rad).
        image_size_wh: (width, height) of the image in pixels.
        n_kernels: K.
        kernel_width_factor: a_h.

    Returns:
        W, shape (2, K) (or (3, K)): row 0 fits x / width, row 1 y / height (row 2 yaw / 2 pi).

    Raises:
        ValueError: a wrongly shaped or non-finite path, or a bad image size.
    """
    path = np.asarray(path_px, dtype=float)
    if path.ndim != 2 or path.shape[1] not in (2, 3) or len(path) < 2:
        raise ValueError(f"path_px must have shape (N >= 2, 2) or (N >= 2, 3); got {path.shape}")
    if not np.all(np.isfinite(path)):
        raise ValueError("path_px contains non-finite values (NaN or inf)")
    size = np.asarray(image_size_wh, dtype=float)
    if size.shape != (2,) or not np.all(size > 0):
        raise ValueError(f"image_size_wh must be (width, height) > 0 pixels; got {image_size_wh}")
    scale = np.r_[size, 2.0 * np.pi][: path.shape[1]]
    return fit_weights((path / scale).T, n_kernels, kernel_width_factor=kernel_width_factor)


class FixedWeightsPolicy(LeafSystem):
    """A policy that ignores the image and outputs given weights W.

    W is a numeric parameter of the system's context: the weights given at construction are
    its default, `SetWeights` changes them in one context, so one built diagram runs episodes
    with many paths (the demonstrator's tries).

    Input port:
        color_image: ImageRgba8U (unused; declared so it plugs in like any policy).
    Output port:
        weights: W flattened row-major, size n_dofs * n_kernels (normalised image units).

    Args:
        weights: W, shape (n_dofs, n_kernels), n_kernels >= 2.
    """

    def __init__(self, weights):
        super().__init__()
        w = np.asarray(weights, dtype=float)
        if w.ndim != 2:
            raise ValueError(f"weights must have shape (n_dofs, n_kernels); got {w.shape}")
        w = check_weights(w)
        self._shape = w.shape
        self._default = w.copy()
        self._parameter = self.DeclareNumericParameter(BasicVector(w.reshape(-1)))
        self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self.DeclareVectorOutputPort(
            "weights",
            BasicVector(w.size),
            self._CalcWeights,
            prerequisites_of_calc={self.all_parameters_ticket()},
        )

    @property
    def weights(self) -> np.ndarray:
        """The default W, shape (n_dofs, n_kernels) (a copy)."""
        return self._default.copy()

    @property
    def n_kernels(self) -> int:
        return int(self._shape[1])

    def SetWeights(self, context, weights) -> None:
        """Sets W in this system's `context` (GetMyMutableContextFromRoot of a root context).

        Raises:
            ValueError: weights of another shape than the constructor's, or non-finite.
        """
        w = np.asarray(weights, dtype=float)
        if w.shape != self._shape:
            raise ValueError(f"weights must have shape {self._shape}; got {w.shape}")
        check_weights(w)
        context.get_mutable_numeric_parameter(self._parameter).SetFromVector(w.reshape(-1))

    def _CalcWeights(self, context, output: BasicVector) -> None:
        output.SetFromVector(context.get_numeric_parameter(self._parameter).value())
