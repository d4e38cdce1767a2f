"""The `rgb2dmp` command: one entry point, subcommands imported only when chosen.

Each subcommand module defines ``add_arguments(parser)`` and ``main(args) -> int | None``.
Refused input (`rgb2dmp.system.errors.InputError`) is printed as one line,
``rgb2dmp <command>: error: ...``, with exit status 2; any other exception is a bug and keeps
its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from rgb2dmp.system.errors import InputError

SUBCOMMANDS = {
    "dmp-demo": ("rgb2dmp.system.dmp_plot", "fit a DMP to a synthetic demo and plot it (PNG)"),
    "generate-demos": (
        "rgb2dmp.diagrams.commands.generate_demos",
        "collect simulated demonstrations",
    ),
    "annotate": (
        "rgb2dmp.diagrams.commands.annotate",
        "a person's demonstrations: draw paths on camera images in a browser",
    ),
    "vary-grasp-demos": (
        "rgb2dmp.diagrams.commands.vary_grasp_demos",
        "scene variants of grasp demos (objects moved away from the swept region)",
    ),
    "redraw-demos": (
        "rgb2dmp.diagrams.commands.redraw_demos",
        "redraw a sim demo set's paths for another first-side rule",
    ),
    "show-dataset": ("rgb2dmp.learned.show_dataset", "grid of dataset samples with paths (PNG)"),
    "show-scenes": (
        "rgb2dmp.diagrams.commands.show_scenes",
        "real unveil images beside simulated renders, with a likeness table (PNG)",
    ),
    "train": ("rgb2dmp.learned.train", "train Resnet-DMP or VIMEDNet"),
    "train-side": (
        "rgb2dmp.learned.train_side",
        "train the neighbours' side network beside a two-sided Resnet-DMP",
    ),
    "evaluate": ("rgb2dmp.learned.evaluate", "RMSE of a checkpoint on dataset splits"),
    "copy-checkpoint": (
        "rgb2dmp.learned.copy_checkpoint",
        "copy a checkpoint for shipping (float16 storage)",
    ),
    "sum-checkpoint": (
        "rgb2dmp.learned.sum_checkpoint",
        "record the SHA-256 sums of a checkpoint written without them",
    ),
    "episodes": ("rgb2dmp.diagrams.commands.episodes", "closed-loop episodes and success rates"),
    "generate-segmentation": (
        "rgb2dmp.diagrams.grasp.segmentation_data",
        "render segmentation samples (image, class mask) of clutter scenes",
    ),
    "train-segmenter": ("rgb2dmp.learned.train_segmenter", "train the clutter segmenter"),
    "evaluate-segmenter": (
        "rgb2dmp.learned.evaluate_segmenter",
        "per-class and target-mask IoU of a segmenter on data splits",
    ),
}


def _usage() -> str:
    lines = ["usage: rgb2dmp <command> [options]", "", "commands:"]
    lines += [f"  {name:<22}{help_}" for name, (_, help_) in SUBCOMMANDS.items()]
    lines += ["", "`rgb2dmp <command> --help` describes each command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"rgb2dmp: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module_name, help_ = SUBCOMMANDS[name]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"rgb2dmp {name}", description=help_)
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return int(module.main(args) or 0)
    except InputError as error:
        print(f"rgb2dmp {name}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
