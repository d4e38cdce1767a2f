"""`rgb2dmp train`: trains Resnet-DMP or VIMEDNet on a demo dataset (the paper's Section III).

The flags are the fields of `rgb2dmp.learned.train_config.TrainConfig`; the run is
`rgb2dmp.learned.train_loop.train`. Outputs in ``--out`` (`rgb2dmp.learned.run_folder`):
  * ``model.safetensors`` + ``config.json``: the best model so far (`rgb2dmp.learned.checkpoint`).
  * ``losses.csv`` and ``losses.png``: per-epoch train and dev losses (and dev RMSE in px).
  * ``last/``: the resume state after the last finished epoch (model, optimizer flattened into
    safetensors, ``state.json``, and with ``--average-from`` the running weight average);
    running the same command again continues from it. A folder holding another run (other
    settings, or any run with ``--no-resume``) or a checkpoint is refused; a new run that
    finishes no epoch (refused data, a diverged first epoch, Ctrl-C) leaves the folder as it
    was. Ctrl-C ends the command with a line saying where the resume state is (exit status 130).

Under ``torchrun --nproc-per-node N rgb2dmp train ...`` N processes share each batch
(`rgb2dmp.learned.distributed`, docs/scaling.md); rank 0 prints and writes ``--out``.
"""

from __future__ import annotations

import argparse
import sys

from rgb2dmp.learned.checkpoint import load_config
from rgb2dmp.learned.config_flags import add_config_arguments, command_line, config_from_args
from rgb2dmp.learned.run_folder import RunFolder, interrupted
from rgb2dmp.learned.train_config import TrainConfig
from rgb2dmp.learned.train_loop import train

__all__ = ["add_arguments", "main"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser, TrainConfig)


def main(args: argparse.Namespace) -> int:
    cfg = config_from_args(TrainConfig, args)
    try:
        summary = train(cfg, command=command_line(TrainConfig, args, "train"))
    except KeyboardInterrupt:
        return interrupted(RunFolder(cfg.out), "train")
    if summary["rank"] != 0:  # under torchrun rank 0 reports
        return 0
    if summary["best_epoch"] < 0:
        print("no checkpoint written (no epoch finished)")
    else:
        epoch = load_config(cfg.out)["epoch"]
        print(
            f"best dev loss {summary['best_dev_loss']:.4g} at epoch {summary['best_epoch'] + 1}; "
            f"checkpoint {cfg.out} (epoch {epoch + 1}); {summary['wall_time_s'] / 60:.1f} min"
        )
    if summary["diverged"] is not None:
        print(f"rgb2dmp train: {summary['diverged']}", file=sys.stderr)
        return 1
    return 0
