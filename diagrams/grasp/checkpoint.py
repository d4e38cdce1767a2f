"""A grasp checkpoint as a policy of the grasp task: the 4-channel Resnet-DMP and its segmenter,
one folder to pass.

    FOLDER/model.safetensors, config.json, losses.*   the Resnet-DMP (`rgb2dmp.learned.checkpoint`;
                                                      3 DoFs, 4 input channels)
    FOLDER/segmenter/                                 the segmenter that finds the target's mask
                                                      (`rgb2dmp.learned.segmenter_checkpoint`)

Each part carries the SHA-256 of its weights in its own config.json, checked when it loads;
`rgb2dmp copy-checkpoint` copies both.

Mask sources (MASK_SOURCES): "segmenter", the policy as shipped (the mask from the RGB image
alone); "oracle", the target's pixels of Drake's label image, a comparison row that tells the
segmenter's share of the failures (never the shipped policy).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from rgb2dmp.learned.checkpoint import load_checkpoint
from rgb2dmp.learned.grasp_perception import GraspPerception
from rgb2dmp.learned.segmenter import Segmenter
from rgb2dmp.learned.segmenter_checkpoint import (
    SEGMENTER_FOLDER,
    is_segmenter_checkpoint,
    load_segmenter,
)
from rgb2dmp.system.errors import InputError

__all__ = [
    "MASK_SOURCES",
    "check_mask_source",
    "SEGMENTER_FOLDER",
    "GraspCheckpointPolicy",
    "load_grasp_checkpoint",
]

MASK_SOURCES = ("segmenter", "oracle")


def check_mask_source(masks: str, what: str = "masks") -> None:
    """Raises InputError naming `what` unless `masks` is one of MASK_SOURCES."""
    if masks not in MASK_SOURCES:
        raise InputError(f"{what} must be one of {list(MASK_SOURCES)}; got {masks!r}")


@dataclass
class GraspCheckpointPolicy:
    """A loaded grasp checkpoint: its network, config and segmenter."""

    folder: str
    model: torch.nn.Module
    config: dict
    segmenter: Segmenter

    def Perception(self, masks: str = "segmenter") -> GraspPerception:
        """A new GraspPerception of the network (one torch thread) with the masks from
        `masks` (one of MASK_SOURCES): the segmenter, or the oracle's ``target_mask`` input."""
        check_mask_source(masks)
        segmenter = self.segmenter if masks == "segmenter" else None
        system = GraspPerception(self.model, self.config, segmenter, threads=1)
        system.set_name(Path(self.folder).name)
        return system


def load_grasp_checkpoint(folder: str | Path) -> GraspCheckpointPolicy:
    """Loads a grasp checkpoint folder (see the module docstring).

    Raises:
        InputError: not a folder, not a grasp network (3 DoFs, 4 channels), no segmenter
            checkpoint in ``segmenter/``, or any error of the loaders.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"grasp checkpoint {folder} is not a folder")
    model, config = load_checkpoint(folder, expect={"n_dofs": 3, "in_channels": 4})
    if not is_segmenter_checkpoint(folder / SEGMENTER_FOLDER):
        raise InputError(
            f"grasp checkpoint {folder} has no segmenter checkpoint in {SEGMENTER_FOLDER}/ (the "
            "policy finds its target with it)"
        )
    segmenter, _ = load_segmenter(folder / SEGMENTER_FOLDER)
    return GraspCheckpointPolicy(str(folder), model, config, segmenter)
