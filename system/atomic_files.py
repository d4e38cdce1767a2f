"""Files written atomically: a reader or a crash never sees one half-written; and a command's
output folder, checked before its work and removed again where the command leaves it empty.

The content goes to a temporary file of a unique hidden name in the same folder, is flushed to
disk and renamed over the final name (`os.replace`, atomic on one file system). Files that belong
together (a training epoch's) are written inside `deferred_interrupt`, so that Ctrl-C does not
stop the process between them.
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from rgb2dmp.system.errors import InputError

__all__ = [
    "check_output_folder",
    "deferred_interrupt",
    "output_folder",
    "write_atomic",
    "write_text_atomic",
]


def write_atomic(path: str | Path, write: Callable[[Path], None]) -> None:
    """Writes `path` atomically: ``write(tmp)`` fills the temporary file, which then replaces
    `path`; where `write` raises, `path` is left as it was and the temporary file is removed."""
    path = Path(path)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: str | Path, text: str) -> None:
    """`write_atomic` of a UTF-8 text."""
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def check_output_folder(path: str | Path, flag: str) -> Path:
    """`path` as a Path, once it can be an output folder: a folder, or not there yet.

    Args:
        path: the folder.
        flag: how the command line names it, for the message (``--out``).

    Raises:
        InputError: `path`, or the nearest of its parents that exists, is not a folder (or
            cannot be looked at).
    """
    path = Path(path)
    try:
        existing = next((p for p in (path, *path.parents) if p.exists()), Path("."))
    except OSError as error:
        raise InputError(f"{flag} {path} cannot be looked at: {error.strerror or error}") from None
    if not existing.is_dir():
        where = "is a file" if existing == path else f"lies under the file {existing}"
        raise InputError(f"{flag} {path} {where}; give a folder")
    return path


def _holds_no_file(folder: Path) -> bool:
    """Whether `folder` and its subfolders hold nothing but folders (no file, no link)."""
    for root, dirs, files in os.walk(folder):
        if files or any(os.path.islink(os.path.join(root, d)) for d in dirs):
            return False
    return True


@contextmanager
def output_folder(path: str | Path | None, flag: str, *, keep_empty: bool = True) -> Iterator[None]:
    """Guards a command's output folder `path` for the block (None: the command has none).

    `check_output_folder` refuses `path` before the block runs. The folders of `path` that were
    not there (it and its missing parents), wherever the block made them, are removed again when
    the block raises (a refusal, an error, an interrupt) and leaves them holding no file; and,
    with `keep_empty` False, also when it ends so. Folders that were there, and every file
    written, stay.

    Raises:
        InputError: `path` cannot be a folder (`check_output_folder`).
    """
    if path is None:
        yield
        return
    path = check_output_folder(path, flag)
    made = [p for p in (path, *path.parents) if not p.exists()]  # the deepest first

    def remove_empty() -> None:
        for folder in made:
            if folder.is_dir() and not folder.is_symlink() and _holds_no_file(folder):
                shutil.rmtree(folder)

    try:
        yield
    except BaseException:
        remove_empty()
        raise
    if not keep_empty:
        remove_empty()


@contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Holds Ctrl-C (SIGINT) back until the end of the block, so that the files the block
    writes are all written or none; then raises it as the handler that was there would. Outside
    the main thread, or where SIGINT's handler is not Python's, the block runs as it is."""
    previous = signal.getsignal(signal.SIGINT)
    if previous is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    frames = []
    signal.signal(signal.SIGINT, lambda signum, frame: frames.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if frames and callable(previous):
        previous(signal.SIGINT, frames[0])
