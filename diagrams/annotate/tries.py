"""A scene's tries on disk: ``DIR/annotate/<split>/<name>/`` of an ``rgb2dmp annotate`` run.

tries.json: the scene's tries (each try's path and outcome) and whether it was skipped,
    rewritten atomically after each try, so that a restart resumes with them.
try_NN_after.png, try_NN_episode.html: an executed try's camera image at the end (the
    executed path drawn in red) and its Meshcat recording.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.system.atomic_files import write_atomic, write_text_atomic
from rgb2dmp.system.errors import InputError

__all__ = ["FILES_FOLDER", "TRIES_FILE", "read_tries", "write_after_png", "write_tries"]

FILES_FOLDER = "annotate"
"""DIR/annotate/ holds the tries' files; not a split's name."""

TRIES_FILE = "tries.json"
"""A scene's record of tries, in its folder under DIR/annotate/<split>/."""


def read_tries(folder: Path, name: str) -> dict:
    """Scene `name`'s record from `folder`/tries.json: {"scene", "tries": [...], "skipped"};
    an empty record where there is no such file.

    Raises:
        InputError: a tries.json that is not JSON, or not an object with a list "tries" and a
            boolean "skipped" (a record without "skipped" reads as not skipped).
    """
    path = Path(folder) / TRIES_FILE
    if not path.is_file():
        return {"scene": name, "tries": [], "skipped": False}
    try:
        log = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path} is not readable JSON ({error}); fix or delete it") from None
    if (
        not isinstance(log, dict)
        or not isinstance(log.get("tries"), list)
        or not isinstance(log.setdefault("skipped", False), bool)
    ):
        raise InputError(
            f"{path} must hold an object with a list 'tries' and a boolean 'skipped'; fix "
            "or delete it"
        )
    return log


def write_tries(folder: Path, log: dict) -> None:
    """Writes a scene's record to `folder`/tries.json atomically (the folder made if needed)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomic(folder / TRIES_FILE, json.dumps(log, indent=1))


def write_after_png(path: Path, image_after: np.ndarray, path_px: np.ndarray) -> None:
    """A try's camera image at the end (RGB uint8) with its executed path (pixels, shape
    (N, 2)) drawn in red, written to `path` atomically."""
    after_bgr = cv2.cvtColor(image_after, cv2.COLOR_RGB2BGR)
    points = np.round(path_px * 16).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(after_bgr, [points], False, (0, 0, 255), 2, cv2.LINE_AA, 4)
    ok, encoded = cv2.imencode(".png", after_bgr)
    assert ok, "PNG encoding of a uint8 image does not fail"
    write_atomic(path, lambda tmp: tmp.write_bytes(encoded.tobytes()))
