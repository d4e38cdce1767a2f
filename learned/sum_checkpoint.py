"""`rgb2dmp sum-checkpoint FOLDER...`: records the SHA-256 of the weights of checkpoints written
without sums (`rgb2dmp.learned.checkpoint.record_sums`), which no loader accepts otherwise.

The sums are those of the files as they are now: record them only for checkpoints whose results
are known (evaluated). A grasp checkpoint's ``segmenter/`` is a checkpoint of its own: name it
too. A folder whose config records sums already is refused; sums are never replaced.
"""

from __future__ import annotations

import argparse

from rgb2dmp.learned.checkpoint import MODEL_FILE, record_sums

__all__ = ["add_arguments", "main"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folders", nargs="+", help="checkpoint folders without sums")


def main(args: argparse.Namespace) -> int:
    for folder in args.folders:
        print(f"{folder}: {MODEL_FILE} SHA-256 {record_sums(folder)}", flush=True)
    return 0
