"""The grasp perception LeafSystem (paper Section V-B): camera image + target kind -> the
4-channel Resnet-DMP's DMP weights (x, y, yaw).

Ports:
  * input ``color_image``: `ImageRgba8U` of any size.
  * input ``target_kind``: an abstract `str` value (``AbstractValue.Make("mug")``), one of
    `rgb2dmp.system.target_kinds.TARGET_KINDS`; any other value is refused (InputError naming
    the kinds) when an output is evaluated.
  * input ``target_mask`` (only in the oracle mode, without a segmenter): `ImageGrey8U` of the
    colour image's size, nonzero = target (e.g. from Drake's label image); the kind is then
    checked but not used.
  * output ``weights``: W', size 3 * K, row-major: row 0 x / width, row 1 y / height (of the
    input image, under its own centre crop as `rgb2dmp.learned.perception.weights_in_image`),
    row 2 yaw / (2 pi), the yaw of the approach axis in the image from +x towards +y. All NaN
    when the target is not found.
  * output ``target_found``: size 1, 1.0 when the target was found, else 0.0: the segmenter
    found no mask (returned None or an empty one), or the mask lies outside the network's centre
    crop. An execution reads it instead of the weights' NaNs ("target not found").

A segmenter is any object with ``target_mask(rgb, kind) -> mask or None``: rgb uint8 (H, W, 3),
kind a str of TARGET_KINDS, the mask bool (H, W), a function of the image and the kind (its
result is cached with them). Its mask goes through
`rgb2dmp.learned.grasp_input.grasp_network_input` (the input the network was trained on) and the
network; as `rgb2dmp.learned.perception.DmpPerception`, they run at most once per distinct image
and kind (and mask, in the oracle mode).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer
from pydrake.systems.sensors import ImageGrey8U, ImageRgba8U

from rgb2dmp.learned.checkpoint import load_checkpoint
from rgb2dmp.learned.dataset import checkpoint_kind
from rgb2dmp.learned.grasp_input import grasp_network_input, target_visible
from rgb2dmp.learned.perception import weights_in_image
from rgb2dmp.system.sample_kinds import GRASP_KIND
from rgb2dmp.system.target_kinds import check_target_kind

__all__ = ["GraspPerception"]


class GraspPerception(LeafSystem):
    """Perception LeafSystem around a grasp checkpoint (see the module docstring).

    Args:
        model: the 4-channel, 3-DoF network (eval mode), e.g. from `load_checkpoint`.
        config: its checkpoint config.
        segmenter: an object with ``target_mask(rgb, kind)``, or None for the oracle mode (a
            ``target_mask`` input port).
        threads: torch CPU threads for the forward pass (None: leave torch's setting).
        inference: how the network runs, one of INFERENCE_MODES
            (`rgb2dmp.learned.network_base`), as for `DmpPerception`.

    Attributes:
        num_network_evaluations: how many forward passes ran.
        last_mask: the target mask of the last prediction (bool, input image size), or None
            when the target was not found.
    """

    def __init__(
        self,
        model: torch.nn.Module,
        config: dict,
        segmenter=None,
        *,
        threads=None,
        inference: str = "exact",
    ):
        super().__init__()
        if checkpoint_kind(config) is not GRASP_KIND:
            raise ValueError(
                "GraspPerception needs a grasp checkpoint (n_dofs 3, in_channels 4); got "
                f"n_dofs {config.get('n_dofs')}, in_channels {config.get('in_channels')}"
            )
        if segmenter is not None and not callable(getattr(segmenter, "target_mask", None)):
            raise ValueError(
                f"segmenter must have a method target_mask(rgb, kind); got {type(segmenter)}"
            )
        self._model = model.for_inference(inference)
        torch.set_flush_denormal(True)  # as DmpPerception: subnormals slow the CPU pass ~5x
        self._config = dict(config)
        self._segmenter = segmenter
        self._threads = threads
        self._shape = (config["n_dofs"], config["n_kernels"])
        self._device = next(model.parameters()).device
        self.num_network_evaluations = 0
        self.last_mask: np.ndarray | None = None
        self._last_key: tuple | None = None
        self._last_weights: np.ndarray | None = None

        self._color_port = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U())
        )
        self._kind_port = self.DeclareAbstractInputPort("target_kind", AbstractValue.Make(""))
        ports = [self._color_port, self._kind_port]
        self._mask_port = None
        if segmenter is None:
            self._mask_port = self.DeclareAbstractInputPort(
                "target_mask", AbstractValue.Make(ImageGrey8U())
            )
            ports.append(self._mask_port)
        self._cache = self.DeclareCacheEntry(
            "grasp weights W' (input-image normalised; NaN: target not found)",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(self._shape)),
                calc=self._CalcNetwork,
            ),
            prerequisites_of_calc={self.input_port_ticket(p.get_index()) for p in ports},
        )
        self.DeclareVectorOutputPort(
            "weights",
            BasicVector(self._shape[0] * self._shape[1]),
            self._CalcWeights,
            prerequisites_of_calc={self._cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "target_found",
            BasicVector(1),
            self._CalcFound,
            prerequisites_of_calc={self._cache.ticket()},
        )

    @classmethod
    def FromCheckpoint(cls, folder: str | Path, segmenter=None, **kwargs) -> GraspPerception:
        """Builds the system from a grasp checkpoint folder (`load_checkpoint`, which refuses any
        other), with a segmenter or, given None, in the oracle mode."""
        model, config = load_checkpoint(folder, expect={"n_dofs": 3, "in_channels": 4})
        return cls(model, config, segmenter, **kwargs)

    @property
    def network(self) -> torch.nn.Module:
        """The network the system runs."""
        return self._model

    @property
    def config(self) -> dict:
        """The checkpoint config."""
        return dict(self._config)

    def get_color_image_input_port(self):
        return self._color_port

    def get_target_kind_input_port(self):
        return self._kind_port

    def get_target_mask_input_port(self):
        if self._mask_port is None:
            raise ValueError("only the oracle mode (no segmenter) takes a target_mask")
        return self._mask_port

    def Predict(self, rgb: np.ndarray, kind: str, mask=None) -> np.ndarray | None:
        """Weights W' for one image, in its normalised coordinates, shape (3, K), or None when
        the target is not found.

        Args:
            rgb: uint8 (H, W, 3).
            kind: one of TARGET_KINDS.
            mask: the target's mask (H, W), nonzero = target, in the oracle mode; with a
                segmenter None (the segmenter's is used).

        Raises:
            InputError: an unknown kind (naming the kinds).
        """
        check_target_kind(kind)
        if self._segmenter is not None:
            mask = self._segmenter.target_mask(rgb, kind)
        size = self._config["input_size"]
        if mask is not None and np.shape(mask) != rgb.shape[:2]:
            raise ValueError(f"the target mask has shape {np.shape(mask)}, the image {rgb.shape}")
        if mask is None or not target_visible(mask, size):
            self.last_mask = None
            return None
        x = grasp_network_input(rgb, mask, size).to(self._device)
        if self._threads is not None:
            torch.set_num_threads(self._threads)
        with torch.no_grad():
            w = self._model(x)[0].cpu().numpy().astype(float)
        self.num_network_evaluations += 1
        self.last_mask = np.asarray(mask) != 0
        return weights_in_image(w, self._config, rgb.shape[0], rgb.shape[1])

    def _CalcNetwork(self, context, value) -> None:
        rgba = np.asarray(self._color_port.Eval(context).data)
        if rgba.size == 0:
            raise ValueError("color_image is empty (0 x 0); connect or fix a camera image")
        rgb = rgba[:, :, :3]
        kind = self._kind_port.Eval(context)
        mask = None
        if self._mask_port is not None:
            mask = np.asarray(self._mask_port.Eval(context).data)[:, :, 0]
        key = (rgb.shape, rgb.tobytes(), kind, None if mask is None else mask.tobytes())
        if key != self._last_key:
            w = self.Predict(np.ascontiguousarray(rgb), kind, mask)
            self._last_weights = np.full(self._shape, np.nan) if w is None else w
            self._last_key = key
        value.set_value(self._last_weights.copy())

    def _CalcWeights(self, context, output) -> None:
        output.SetFromVector(np.asarray(self._cache.Eval(context)).reshape(-1))

    def _CalcFound(self, context, output) -> None:
        found = np.isfinite(self._cache.Eval(context)).all()
        output.SetFromVector([1.0 if found else 0.0])
