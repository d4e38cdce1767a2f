"""The Resnet-DMP perception LeafSystem: camera image -> DMP weights and image-plane path.

Ports:
  * input ``color_image``: `ImageRgba8U` of any size; centre-cropped by its short side and
    resized to the checkpoint's input size, as in training.
  * input ``mask`` (only for 4-channel checkpoints, RGB + mask): `ImageGrey8U` of the same size
    as the colour image; nonzero pixels are the mask.
  * inputs ``X_WC`` (`RigidTransform`, the camera pose when the image was taken),
    ``camera_intrinsics`` (vector of 4: fx, fy, cx, cy in pixels of the colour image) and
    ``task_plane`` (vector of 6: a point of the plane p_WP then its normal n_W, world, m), only
    for checkpoints conditioned on the camera's viewpoint (`rgb2dmp.learned.view_head`): the
    network gets `rgb2dmp.system.viewpoint.view_features` of them beside the image.
  * with a side network (`rgb2dmp.learned.side_net`, from a side checkpoint), the path's side
    is the one it sees from the other leaves' hinges around the path's start in the full-size
    image (its window scaled by fx over the view's distance), the path network's own where it
    sees as many on either side.
  * output ``weights``: W', size n_dofs * K, row-major (row 0 x, row 1 y, [row 2 yaw / 2 pi]),
    in normalised coordinates of the input image (x / width, y / height).
  * output ``path_xy``: the decoded path, size 2 * N, row-major: N x values then N y values,
    normalised as the weights.

The network predicts paths normalised by the training image size (640 x 480) under the same
centre crop. For an input of another size the crop differs, so the prediction is mapped through
training crop -> network input -> input crop^-1. That map is a per-axis scale and offset, and
the DMP kernels sum to one, so it applies to the weights exactly as to the path
(`weights_in_image`; a yaw row is left as it is: the crop and resize scale x and y alike).

A grasp checkpoint (x, y and yaw from the target's disc: `dataset.checkpoint_kind` is
`GRASP_KIND`) is refused here: `rgb2dmp.learned.grasp_perception.GraspPerception` builds its
input and runs it.

The network runs at most once per distinct image: the outputs depend only on a cache entry
whose prerequisites are the input ports, and that entry also remembers the last image's bytes,
so a camera re-publishing the same image each step costs a byte comparison, not a forward pass.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer
from pydrake.systems.sensors import ImageGrey8U, ImageRgba8U

from rgb2dmp.learned.checkpoint import config_view_features, load_checkpoint
from rgb2dmp.learned.dataset import checkpoint_kind
from rgb2dmp.learned.preprocess import (
    apply_to_points,
    center_crop_resize,
    center_crop_resize_matrix,
)
from rgb2dmp.learned.side_checkpoint import is_side_checkpoint, load_side_checkpoint
from rgb2dmp.learned.side_net import side_crop, side_from_logits
from rgb2dmp.learned.view_head import path_of_side, side_of_logit
from rgb2dmp.system.dmp_path import kernel_matrix
from rgb2dmp.system.sample_kinds import GRASP_KIND
from rgb2dmp.system.viewpoint import VIEW_FEATURE_NAMES, view_features

__all__ = ["DmpPerception", "load_perception_parts", "network_input", "weights_in_image"]


def network_input(rgb: np.ndarray, config: dict, mask: np.ndarray | None = None) -> torch.Tensor:
    """The network's input tensor for one image, exactly as in training.

    Args:
        rgb: RGB image, uint8, shape (H, W, 3).
        config: checkpoint config (input_size, in_channels, grayscale).
        mask: uint8 mask, shape (H, W), for 4-channel checkpoints (nonzero = mask).

    Returns:
        uint8 tensor, shape (1, C, S, S).
    """
    size = config["input_size"]
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8 with shape (H, W, 3); got {rgb.dtype} {rgb.shape}")
    image = center_crop_resize(np.ascontiguousarray(rgb), size)
    if config["grayscale"]:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)[:, :, None]
    if config["in_channels"] == 4:
        if mask is None or mask.shape != rgb.shape[:2]:
            shape = None if mask is None else mask.shape
            raise ValueError(f"mask must have shape {rgb.shape[:2]}; got {shape}")
        m = np.where(mask > 0, 255, 0).astype(np.uint8)[:, :, None]
        m = center_crop_resize(m, size).reshape(size, size, 1)
        image = np.concatenate([image, m], axis=2)
    return torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1))).unsqueeze(0)


def _axis_affine(config: dict, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(scale, offset), shape (2,) each: training-normalised xy -> input-normalised xy."""
    size = config["input_size"]
    h_ref, w_ref = config["image_size_hw"]
    ref = center_crop_resize_matrix(h_ref, w_ref, size)
    inp = np.linalg.inv(center_crop_resize_matrix(height, width, size))
    corners = np.array([[0.0, 0.0], [1.0, 1.0]])
    px = apply_to_points(inp @ ref, corners * [w_ref, h_ref]) / [width, height]
    return px[1] - px[0], px[0]


def weights_in_image(weights: np.ndarray, config: dict, height: int, width: int) -> np.ndarray:
    """The network's weights W' (n_dofs, K), normalised by the training images under their
    crop, in the normalised coordinates of an input image of (height, width) under its own crop
    (see the module docstring); a copy."""
    scale, offset = _axis_affine(config, height, width)
    w = np.array(weights, dtype=float)
    w[:2] = w[:2] * scale[:, None] + offset[:, None]
    return w


def load_perception_parts(folder: str | Path) -> dict:
    """The `DmpPerception` arguments of a checkpoint folder: ``model`` and ``config``,
    and for a side checkpoint (`load_side_checkpoint`) also ``side_net`` and
    ``side_probability``."""
    if is_side_checkpoint(folder):
        side_net, side_config, model, config = load_side_checkpoint(folder)
        probability = side_config["min_probability"]
        return dict(model=model, config=config, side_net=side_net, side_probability=probability)
    model, config = load_checkpoint(folder)
    return dict(model=model, config=config)


class DmpPerception(LeafSystem):
    """Perception LeafSystem around a Resnet-DMP (or VIMEDNet) checkpoint.

    Args:
        model: the network (eval mode), e.g. from `load_checkpoint`.
        config: its checkpoint config.
        n_points: N, points of the ``path_xy`` output (phases equally spaced on [0, 1]).
        threads: torch CPU threads for the forward pass (None: leave torch's setting).
        inference: how the network runs, one of INFERENCE_MODES (`NetworkBase.for_inference`):
            "exact" (the default) as given, exactly as it was evaluated; "folded" its float32
            copy with BatchNorm folded into the convolutions (the same paths up to rounding,
            1.5 times faster at 128 px); "folded-bfloat16" that copy with the bfloat16 trunk
            (1.6 times faster at 224 px on a CPU with AMX, paths within about 1 px).
        side_net: a `NeighbourSideNet` that chooses a two-sided network's side (see the module
            docstring), or None.
        side_probability: the side network's class decides where its probability is at least
            this (`side_from_logits`; a side checkpoint's ``min_probability``).
        side_inference: how the side network runs, one of INFERENCE_MODES as for `inference`
            ("folded-bfloat16": about 3 times faster on a CPU with AMX, slower without; logits
            within about 0.01).

    Attributes:
        num_network_evaluations: how many forward passes ran (for tests and benchmarks).
        last_side: with a side network, the side of the last prediction (+1: image right).
        last_path_network_side: the side the path network alone chose for it.
    """

    def __init__(
        self,
        model: torch.nn.Module,
        config: dict,
        *,
        n_points: int = 50,
        threads=None,
        inference: str = "exact",
        side_net: torch.nn.Module | None = None,
        side_probability: float = 0.0,
        side_inference: str = "exact",
    ):
        super().__init__()
        if side_net is not None and not config_view_features(config):
            raise ValueError("a side network needs a two-sided (view-conditioned) checkpoint")
        self._side_net = None if side_net is None else side_net.for_inference(side_inference)
        self._side_probability = float(side_probability)
        if int(n_points) != n_points or n_points < 2:
            raise ValueError(f"n_points must be an integer >= 2; got {n_points}")
        if config["n_dofs"] < 2:
            raise ValueError(f"config n_dofs must be >= 2; got {config['n_dofs']}")
        if checkpoint_kind(config) is GRASP_KIND:
            raise ValueError(
                "a grasp checkpoint (x, y, yaw from the target's disc) runs in "
                "rgb2dmp.learned.grasp_perception.GraspPerception, not DmpPerception"
            )
        self._model = model.for_inference(inference)
        # Trained weights give subnormal activations that make the CPU forward pass ~5x slower;
        # flushing them to zero is a process-wide torch setting (x86 only, harmless elsewhere).
        torch.set_flush_denormal(True)
        self._config = dict(config)
        self._threads = threads
        self._n_dofs = config["n_dofs"]
        self._n_kernels = config["n_kernels"]
        self._n_points = int(n_points)
        self._phi = kernel_matrix(
            np.linspace(0.0, 1.0, self._n_points), self._n_kernels, config["kernel_width_factor"]
        )
        self._device = next(model.parameters()).device
        self.num_network_evaluations = 0
        self.last_side = self.last_path_network_side = None
        self._last_key: tuple | None = None
        self._last_weights: np.ndarray | None = None

        self._color_port = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U())
        )
        tickets = {self.input_port_ticket(self._color_port.get_index())}
        self._mask_port = None
        if config["in_channels"] == 4:
            self._mask_port = self.DeclareAbstractInputPort(
                "mask", AbstractValue.Make(ImageGrey8U())
            )
            tickets.add(self.input_port_ticket(self._mask_port.get_index()))
        self._pose_port = self._intrinsics_port = self._plane_port = None
        if config_view_features(config):
            self._pose_port = self.DeclareAbstractInputPort(
                "X_WC", AbstractValue.Make(RigidTransform())
            )
            self._intrinsics_port = self.DeclareVectorInputPort("camera_intrinsics", 4)
            self._plane_port = self.DeclareVectorInputPort("task_plane", 6)
            for port in (self._pose_port, self._intrinsics_port, self._plane_port):
                tickets.add(self.input_port_ticket(port.get_index()))
        self._cache = self.DeclareCacheEntry(
            "network weights W' (input-image normalised)",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros((self._n_dofs, self._n_kernels))),
                calc=self._CalcNetwork,
            ),
            prerequisites_of_calc=tickets,
        )
        self.DeclareVectorOutputPort(
            "weights",
            BasicVector(self._n_dofs * self._n_kernels),
            self._CalcWeights,
            prerequisites_of_calc={self._cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "path_xy",
            BasicVector(2 * self._n_points),
            self._CalcPath,
            prerequisites_of_calc={self._cache.ticket()},
        )

    @classmethod
    def FromCheckpoint(cls, folder: str | Path, **kwargs) -> DmpPerception:
        """Builds the system from a checkpoint folder (see `load_checkpoint`), or from a side
        checkpoint and its path network (`load_side_checkpoint`)."""
        return cls(**load_perception_parts(folder), **kwargs)

    @property
    def network(self) -> torch.nn.Module:
        """The network the system runs: the one given, in eval mode, or its inference copy."""
        return self._model

    @property
    def config(self) -> dict:
        """The checkpoint config."""
        return dict(self._config)

    def get_color_image_input_port(self):
        return self._color_port

    def get_mask_input_port(self):
        if self._mask_port is None:
            raise ValueError("this checkpoint takes no mask (in_channels != 4)")
        return self._mask_port

    def _ViewPort(self, port, what: str):
        if port is None:
            raise ValueError(f"this checkpoint takes no {what} (not view-conditioned)")
        return port

    def get_X_WC_input_port(self):
        return self._ViewPort(self._pose_port, "camera pose")

    def get_camera_intrinsics_input_port(self):
        return self._ViewPort(self._intrinsics_port, "camera intrinsics")

    def get_task_plane_input_port(self):
        return self._ViewPort(self._plane_port, "task plane")

    def Predict(
        self,
        rgb: np.ndarray,
        mask: np.ndarray | None = None,
        view: np.ndarray | None = None,
        fx: float | None = None,
    ) -> np.ndarray:
        """Weights W' for one RGB image, in its normalised coordinates, shape (n_dofs, K).

        Args:
            rgb: uint8 (H, W, 3).
            mask: uint8 (H, W), for 4-channel checkpoints.
            view: the view features of this image, shape (3,) (its foot pixel normalised by
                this image's size), for view-conditioned checkpoints.
            fx: the camera's focal length in pixels of this image, with a side network.
        """
        x = network_input(rgb, self._config, mask).to(self._device)
        if self._threads is not None:
            torch.set_num_threads(self._threads)
        scale, offset = _axis_affine(self._config, rgb.shape[0], rgb.shape[1])
        args = [x]
        if self._pose_port is not None:
            v = np.array(view, dtype=float).reshape(-1) if view is not None else None
            if v is None or v.shape != (len(VIEW_FEATURE_NAMES),):
                raise ValueError(
                    f"view must have shape ({len(VIEW_FEATURE_NAMES)},) "
                    f"({', '.join(VIEW_FEATURE_NAMES)}); got {None if v is None else v.shape}"
                )
            v[:2] = (v[:2] - offset) / scale  # into the training images' normalisation
            args.append(torch.tensor(v, dtype=torch.float32).unsqueeze(0).to(self._device))
        with torch.no_grad():
            if self._side_net is None:
                w = self._model(*args)[0].cpu().numpy().astype(float)
            else:
                w = self._WithSideNet(rgb, args, scale, offset, fx)
        self.num_network_evaluations += 1
        return weights_in_image(w, self._config, rgb.shape[0], rgb.shape[1])

    def _WithSideNet(self, rgb, args, scale, offset, fx) -> np.ndarray:
        """The path of the side the side network chooses (see the module docstring)."""
        if fx is None or not (np.isfinite(fx) and fx > 0):
            raise ValueError(f"a side network needs the camera's fx > 0 (pixels); got {fx}")
        right, left, logit = self._model.forward_sides(*args)
        start = self._model.view_head.path_start(right, left)[0].cpu().numpy().astype(float)
        start_px = (start * scale + offset) * [rgb.shape[1], rgb.shape[0]]
        distance = float(args[1][0, 2])
        window = side_crop(rgb, start_px, fx, distance).transpose(2, 0, 1)
        logits = self._side_net(torch.from_numpy(np.ascontiguousarray(window))[None])
        fallback = side_of_logit(logit)
        side = side_from_logits(logits, fallback, self._side_probability)
        self.last_side, self.last_path_network_side = int(side[0]), int(fallback[0])
        return path_of_side(right, left, side)[0].cpu().numpy().astype(float)

    def _CalcNetwork(self, context, value) -> None:
        image = self._color_port.Eval(context)
        rgba = np.asarray(image.data)
        if rgba.size == 0:
            raise ValueError("color_image is empty (0 x 0); connect or fix a camera image")
        rgb = rgba[:, :, :3]
        mask = None
        if self._mask_port is not None:
            m = self._mask_port.Eval(context)
            mask = np.asarray(m.data)[:, :, 0]
        view = fx = None
        if self._pose_port is not None:
            plane = self._plane_port.Eval(context)
            intrinsics = self._intrinsics_port.Eval(context)
            fx = float(intrinsics[0])
            view = view_features(
                self._pose_port.Eval(context),
                intrinsics,
                (rgb.shape[1], rgb.shape[0]),
                plane[:3],
                plane[3:],
            )
        key = (
            rgb.shape,
            rgb.tobytes(),
            None if mask is None else mask.tobytes(),
            None if view is None else view.tobytes(),
        )
        if key != self._last_key:
            self._last_weights = self.Predict(rgb, mask, view, fx)
            self._last_key = key
        value.set_value(self._last_weights.copy())

    def _CalcWeights(self, context, output) -> None:
        w = self._cache.Eval(context)
        output.SetFromVector(np.asarray(w).reshape(-1))

    def _CalcPath(self, context, output) -> None:
        w = np.asarray(self._cache.Eval(context))
        output.SetFromVector((w[:2] @ self._phi).reshape(-1))
