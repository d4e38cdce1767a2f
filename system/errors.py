"""The error of refused input: what a user gave that the project cannot take.

`InputError` is a ValueError, so callers that catch ValueError still do; the `rgb2dmp` command
prints it as one line (``rgb2dmp <command>: error: ...``, exit 2), where any other exception is
a bug and keeps its traceback.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Refused input (an argument, a file, a folder); the message names it and what was
    expected."""
