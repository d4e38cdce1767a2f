"""Checks of a command's integer options, before any work: a value below its option's minimum
is refused with an `InputError` naming the flag (``--name``, dashes for underscores)."""

from __future__ import annotations

import argparse

from rgb2dmp.system.errors import InputError

__all__ = ["check_at_least"]


def check_at_least(args: argparse.Namespace, minimums: dict[str, int]) -> None:
    """Refuses the first option of `minimums` (an attribute name of `args`) below its minimum.

    Raises:
        InputError: ``--<name> must be >= <minimum>; got <value>``.
    """
    for name, minimum in minimums.items():
        value = getattr(args, name)
        if value < minimum:
            raise InputError(f"--{name.replace('_', '-')} must be >= {minimum}; got {value}")
