"""A grasp checkpoint as a policy of the grasp task: the 4-channel Resnet-DMP and its segmenter,
one folder to pass.

    FOLDER/model.safetensors, config.json, losses.*   the Resnet-DMP (`rgb2dmp.learned.checkpoint`;
                                                      3 DoFs, 4 input channels)
    FOLDER/segmenter/                                 the segmenter that finds the target's mask
                                                      (`rgb2dmp.learned.segmenter_checkpoint`)

Each part carries the SHA-256 of its weights in its own config.json, checked when it loads;
`rgb2dmp copy-checkpoint` copies both. `CheckCheckpointTask` tells which task a checkpoint
folder serves (a grasp checkpoint the grasp task; a path or side checkpoint of two DoFs the
unveil task) and refuses the other one by name.

Mask sources (MASK_SOURCES): "segmenter", the policy as shipped (the mask from the RGB image
alone); "oracle", the target's pixels of Drake's label image, a comparison row that tells the
segmenter's share of the failures (never the shipped policy).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from rgb2dmp.learned.checkpoint import (
    SEGMENTER_ARCHITECTURE,
    SIDE_ARCHITECTURE,
    is_grasp_config,
    load_checkpoint,
    read_config_json,
)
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
    "CheckCheckpointTask",
    "CheckMaskSource",
    "SEGMENTER_FOLDER",
    "GraspCheckpointPolicy",
    "LoadGraspCheckpoint",
]

MASK_SOURCES = ("segmenter", "oracle")


def CheckMaskSource(masks: str, what: str = "masks") -> None:
    """Raises InputError naming `what` unless `masks` is one of MASK_SOURCES."""
    if masks not in MASK_SOURCES:
        raise InputError(f"{what} must be one of {list(MASK_SOURCES)}; got {masks!r}")


def _CheckpointTask(config: dict) -> tuple[str | None, str]:
    """(the task a checkpoint's network serves, None for a segmenter; what it is, in words)."""
    architecture = config.get("architecture")
    if architecture == SEGMENTER_ARCHITECTURE:
        return None, f"a segmenter checkpoint (the {SEGMENTER_FOLDER}/ of a grasp checkpoint)"
    if architecture == SIDE_ARCHITECTURE:
        return "unveil", "a side checkpoint (the unveil task's side network)"
    if is_grasp_config(config):
        return "grasp", "a grasp checkpoint (x, y and yaw from the image and the target)"
    dofs, channels = config.get("n_dofs"), config.get("in_channels")
    return "unveil", f"an unveil path checkpoint (n_dofs {dofs}, in_channels {channels})"


def CheckCheckpointTask(folder: str | Path, task: str) -> None:
    """Refuses checkpoint folder `folder` (a ``--policy`` of `rgb2dmp episodes`) unless its
    network serves `task` ("unveil" or "grasp"); reads its config.json only.

    Raises:
        InputError: one line naming the folder and what it is: a grasp checkpoint (3 DoFs from 4
            channels) for the unveil task, a path or side checkpoint of the unveil task for the
            grasp task, a segmenter checkpoint (a part of a grasp checkpoint) for either; or
            no readable config.json.
    """
    serves, kind = _CheckpointTask(read_config_json(folder))
    if serves == task:
        return
    fix = f"run it with --task {serves}" if serves else "give the grasp checkpoint folder"
    raise InputError(f"--policy {folder} is {kind}, not a policy of the {task} task; {fix}")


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
        CheckMaskSource(masks)
        segmenter = self.segmenter if masks == "segmenter" else None
        system = GraspPerception(self.model, self.config, segmenter, threads=1)
        system.set_name(Path(self.folder).name)
        return system


def LoadGraspCheckpoint(folder: str | Path) -> GraspCheckpointPolicy:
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
