"""`rgb2dmp train` for the sim checkpoints, with the horizontal flip switched off.

Why: in the simulated demos the sweep goes to the side the tool arm stands on (the
demonstrator's `PreferredSide`; 127 of the 143 demos sweep to image right), and the tool arm is
not in the captured image. A flipped image therefore looks like a plausible scene whose path goes
the other way, with nothing in the image to tell the two apart: with the default flip_p = 0.5 the
best a network can do is the average of both sides (measured: Resnet-DMP stayed at 36-64 px raw
dev RMSE after 37 epochs, VIMEDNet at 61 px, both worse than the mean path's 47 px). Every other
augmentation keeps the paper's defaults.

Usage: exactly the flags of `rgb2dmp train` (this script runs its code: `learned/train.py`):
    .venv/bin/python learned/checkpoints/unveil_sim_resnet18/train_sim.py --model resnet18_dmp \
        --data data/unveil_sim --out runs/sim_resnet18_noflip ...
The checkpoint's config.json records this script's command line.
"""

from __future__ import annotations

import argparse
import shlex
import sys

from rgb2dmp.learned import train as train_module

SCRIPT = "learned/checkpoints/unveil_sim_resnet18/train_sim.py"


def _CommandLine(args: argparse.Namespace, original=train_module.command_line) -> str:
    parts = shlex.split(original(args))[2:]  # drop "rgb2dmp train"
    return shlex.join(["python", SCRIPT, *parts])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    train_module.add_arguments(parser)
    args = parser.parse_args(argv)
    args.flip_p = 0.0  # what `rgb2dmp train --flip-p 0` does; this launcher predates the flag
    train_module.command_line = _CommandLine
    return int(train_module.main(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
