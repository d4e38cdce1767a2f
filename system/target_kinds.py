"""The kinds of object the grasp task's target can be (paper Section V-B): one place for the
scene, the demonstrator, the segmenter and the perception system (no numpy, no Drake)."""

from __future__ import annotations

from rgb2dmp.system.errors import InputError

__all__ = ["TARGET_KINDS", "check_target_kind"]

TARGET_KINDS = ("mug", "can", "box", "ball")
"""The target kinds a user may name, in this order (a kind's index is its position)."""


def check_target_kind(kind, what: str = "target_kind") -> str:
    """`kind` when it is one of TARGET_KINDS.

    Raises:
        InputError: naming `what` and the kinds, for anything else.
    """
    if not isinstance(kind, str) or kind not in TARGET_KINDS:
        raise InputError(f"{what} must be one of {list(TARGET_KINDS)}; got {kind!r}")
    return kind
