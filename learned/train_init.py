"""The network a training run starts from, and its optimizer's parameter groups: from scratch
with the head at the mean demo, or from a checkpoint's weights (``--init-from``, refused where
they fail the SHA-256 its config records, as every load refuses them)."""

from __future__ import annotations

import numpy as np
from torch import nn

from rgb2dmp.learned.checkpoint import (
    build_model,
    config_view_features,
    load_checkpoint,
    load_config,
)
from rgb2dmp.learned.dataset import DemoDataset
from rgb2dmp.system.dmp_path import fit_weights
from rgb2dmp.system.errors import InputError

__all__ = ["SIDE_LR_SCALE", "init_model", "mean_demo_weights", "parameter_groups"]

SIDE_LR_SCALE = 10.0
"""Learning-rate factor of a two-sided network's side classifier: a small, new layer that
fine-tuning at the backbone's rate (1e-4 - 2e-4) leaves near chance for tens of epochs."""


def mean_demo_weights(dataset: DemoDataset, n_kernels: int) -> np.ndarray:
    """Mean least-squares DMP weights of the raw training paths (normalised, the yaw / 2 pi of a
    grasp set), shape (n_dofs, n_kernels)."""
    w = [fit_weights(s.path_normalized.T, n_kernels) for s in dataset.samples]
    return np.mean(w, axis=0)


def _expected(arch: dict, init_views: int) -> dict:
    """The config values an ``--init-from`` checkpoint with `init_views` view features must
    share with the run's architecture config `arch`: all but the input size and the view
    features."""
    same = {key: value for key, value in arch.items() if key != "input_size"}
    same["model_kwargs"] = {k: v for k, v in arch["model_kwargs"].items() if k != "n_view_features"}
    if init_views:
        same["model_kwargs"]["n_view_features"] = init_views
    return same


def init_model(arch: dict, init_from: str) -> tuple[nn.Module, dict]:
    """The run's model started from a checkpoint: same architecture config but the input size
    (the weights do not depend on it: a 128 px model may start a 224 px run) and the view
    features: an image-only checkpoint starts a two-sided run (its head becomes the right path,
    the left path starts as its mirror), a two-sided one starts an image-only run (its backbone
    and right path). Returns the model and the checkpoint's config.

    Raises:
        InputError: naming ``--init-from``: the checkpoint is refused by `load_checkpoint` (its
            weights' SHA-256 included), or its architecture or tensors do not fit the run's
            network.
    """
    try:
        init_views = config_view_features(load_config(init_from))
        init, init_config = load_checkpoint(init_from, expect=_expected(arch, init_views))
    except InputError as error:
        raise InputError(f"--init-from {init_from}: {error}") from None
    if init_views == config_view_features(arch):
        return init, init_config
    model = build_model(arch)
    state = {k: v for k, v in init.state_dict().items() if not k.startswith("view_head.")}
    result = model.load_state_dict(state, strict=False)
    new = [k for k in result.missing_keys if not k.startswith("view_head.")]
    if new or result.unexpected_keys:
        raise InputError(
            f"--init-from {init_from}: tensors do not match the run's network "
            f"(missing {new}, unexpected {result.unexpected_keys})"
        )
    if model.view_head is not None:
        model.view_head.init_other_as_mirror(model.head)
    return model, init_config


def parameter_groups(model: nn.Module) -> list[dict]:
    """Adam's parameter groups, each with its ``lr_scale``: the side classifier of a two-sided
    network at SIDE_LR_SCALE times the rest's rate."""
    if model.view_head is None:
        return [{"params": list(model.parameters()), "lr_scale": 1.0}]
    side = model.view_head.side
    side_ids = {id(p) for p in side.parameters()}
    rest = [p for p in model.parameters() if id(p) not in side_ids]
    return [
        {"params": rest, "lr_scale": 1.0},
        {"params": list(side.parameters()), "lr_scale": SIDE_LR_SCALE},
    ]
