"""`TrainConfig`: the settings of ``rgb2dmp train`` (each field a flag, `config_flags`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from rgb2dmp.learned.checkpoint import ARCHITECTURES, MIN_INPUT_SIZES
from rgb2dmp.learned.config_flags import flag
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import dataset_roots

__all__ = ["RESUMABLE_CHANGES", "TrainConfig"]

RESUMABLE_CHANGES = frozenset(
    {"epochs", "max_minutes", "workers", "device", "threads", "bfloat16", "progress", "resume"}
)
"""Fields a resumed run may change; all others must equal the run's (`TrainConfig.settings`)."""
_MINIMUMS = {
    "epochs": 1,
    "batch_size": 1,
    "lr_halve_every": 1,
    "copies": 1,
    "threads": 1,
    "n_kernels": 2,
    "n_points": 2,
    "dev_copies": 0,
    "workers": 0,
    "seed": 0,
}
"""The smallest value of each integer setting (input_size: the model's `MIN_INPUT_SIZES`)."""


@dataclass
class TrainConfig:
    """Training settings (the CLI flags); each field's help (its metadata) says what it is.

    The data choose the network's shape: a grasp set (`rgb2dmp.system.samples`) trains a
    4-channel, 3-DoF network (x, y, yaw), any other set a 3-channel, 2-DoF one; the checkpoint
    records them as ``in_channels`` and ``n_dofs``.

    The shipped unveil networks' ``train_config`` also holds ``smooth_l1_beta`` (1.0),
    ``flip_consistency`` (None) and ``channels_last`` (True): the loss and the memory layout
    every run here has, so they are not fields.
    """

    model: str = field(
        default="resnet18_dmp",
        metadata=flag("network", required=True, choices=sorted(ARCHITECTURES)),
    )
    data: list[str] = field(
        default_factory=list,
        metadata=flag(
            "dataset directories (each with train/, dev/); their samples are pooled",
            required=True,
        ),
    )
    out: str = field(default="", metadata=flag("checkpoint folder (created)", required=True))
    epochs: int = field(
        default=150, metadata=flag("passes over the augmented training copies (paper 150)")
    )
    batch_size: int = field(default=32, metadata=flag("images per step (paper 32)"))
    lr: float = field(default=1e-3, metadata=flag("initial Adam learning rate (paper 1e-3)"))
    lr_halve_every: int = field(
        default=40, metadata=flag("epochs between halvings of the learning rate (paper 40)")
    )
    input_size: int | None = field(
        default=None,
        metadata=flag("network input side, px (default 224 for resnet18_dmp, 256 for vimednet)"),
    )
    copies: int = field(
        default=100, metadata=flag("augmented copies of each training sample per epoch")
    )
    dev_copies: int = field(
        default=4,
        metadata=flag(
            "augmented copies of each dev sample in the fixed dev set; 0: the best model is "
            "chosen on the raw dev samples"
        ),
    )
    n_kernels: int = field(default=10, metadata=flag("DMP kernels K"))
    n_points: int = field(default=50, metadata=flag("path points N compared by the loss"))
    seed: int = field(default=0, metadata=flag("seed of initialisation, shuffling, augmentation"))
    workers: int = field(
        default=0, metadata=flag("DataLoader worker processes (0: load in the main process)")
    )
    device: str = field(
        default="cpu",
        metadata=flag("cuda, cpu or auto (CUDA when present)", choices=("cpu", "cuda", "auto")),
    )
    threads: int = field(default=2, metadata=flag("torch CPU threads"))
    max_minutes: float | None = field(
        default=None,
        metadata=flag(
            "stop after the epoch that would overrun this wall time, min (all runs of this "
            "--out together); none: no limit"
        ),
    )
    bfloat16: bool = field(
        default=False,
        metadata=flag(
            "convolutional trunk under bfloat16 autocast, weights, heads and loss float32 "
            "(1.8-3 times faster on a CPU with AMX); the saved model is float32"
        ),
    )
    flip_p: float = field(
        default=0.5,
        metadata=flag(
            "probability of the horizontal-flip augmentation (paper 0.5; 0 where a flipped "
            "image is not a plausible demo, see learned/checkpoints/README.md)"
        ),
    )
    storage_dtype: str = field(
        default="float32",
        metadata=flag("the best model's tensors", choices=("float32", "float16")),
    )
    first_try_only: bool = field(
        default=False,
        metadata=flag(
            "train and select on the demos unveiled by the demonstrator's first sweep only "
            "(meta.tries == 1): the others sweep to the other side in scenes that look alike"
        ),
    )
    init_from: str | None = field(
        default=None,
        metadata=flag(
            "start from this checkpoint's weights (fine-tuning): same architecture but any "
            "input size; an image-only checkpoint starts a --view-features run (its head the "
            "right path, the left its mirror)",
            metavar="CHECKPOINT",
        ),
    )
    average_from: int | None = field(
        default=None,
        metadata=flag(
            "from this epoch on (1-based) average the weights with equal weight "
            "(rgb2dmp.learned.weight_average); evaluate and keep the average",
            metavar="EPOCH",
        ),
    )
    view_features: bool = field(
        default=False,
        metadata=flag(
            "a two-sided network conditioned on the camera's viewpoint (meta.camera.X_WC and "
            "meta.task_plane; rgb2dmp.learned.view_head)"
        ),
    )
    progress: bool = field(default=True, metadata=flag("no tqdm progress bar"))
    resume: bool = field(
        default=True,
        metadata=flag("never continue a run: refuse an --out that holds one"),
    )

    def __post_init__(self):
        if self.model not in ARCHITECTURES:
            raise InputError(f"model must be one of {sorted(ARCHITECTURES)}; got {self.model!r}")
        if self.input_size is None:
            self.input_size = 256 if self.model == "vimednet" else 224
        for name, low in {**_MINIMUMS, "input_size": MIN_INPUT_SIZES[self.model]}.items():
            if int(getattr(self, name)) < low:
                raise InputError(f"{name} must be >= {low}; got {getattr(self, name)}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise InputError(f"lr must be a finite number > 0; got {self.lr}")
        if self.device not in ("cpu", "cuda", "auto"):
            raise InputError(f"device must be cpu, cuda or auto; got {self.device!r}")
        if self.max_minutes is not None and not (
            math.isfinite(self.max_minutes) and self.max_minutes > 0
        ):
            raise InputError(
                f"max_minutes must be a finite number > 0 (none: no limit); got {self.max_minutes}"
            )
        if not self.out:
            raise InputError("data and out must be given")
        self.data = [str(d) for d in dataset_roots(self.data)]
        if not 0.0 <= self.flip_p <= 1.0:
            raise InputError(f"flip_p must be in [0, 1]; got {self.flip_p}")
        if self.average_from is not None and not 1 <= int(self.average_from) <= self.epochs:
            raise InputError(
                f"average_from must be an epoch in [1, epochs = {self.epochs}] (from a later one "
                f"none is averaged); got {self.average_from}"
            )

    def settings(self) -> dict:
        """The fields a resumed run must share with the run it continues."""
        return {k: v for k, v in asdict(self).items() if k not in RESUMABLE_CHANGES}
