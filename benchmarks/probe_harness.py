"""The probe's harness (benchmarks/bad_inputs.py): commands run in new processes, their
outcome judged, and fixtures copied into a temporary folder."""

from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from safetensors.numpy import load_file, save_file

from rgb2dmp.system.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = ROOT / "learned" / "checkpoints"
OUTCOMES = ("refused", "done right", "traceback", "silent", "lost", "hang")


@dataclass
class Run:
    """One finished command."""

    rc: int | None
    out: str
    err: str
    timed_out: bool


def cli_module() -> str:
    """The console command's module (`pyproject.toml`'s [project.scripts])."""
    text = (ROOT / "pyproject.toml").read_text()
    match = re.search(r'^rgb2dmp = "([\w.]+):main"', text, re.MULTILINE)
    return match.group(1)


def cli(args: list[str], timeout: float = 120.0, interrupt_after: float | None = None) -> Run:
    """Runs `rgb2dmp ARGS` in a new process; with interrupt_after, sends SIGINT after that
    many seconds."""
    command = [
        sys.executable,
        "-c",
        f"import sys; from {cli_module()} import main; sys.exit(main())",
    ]
    process = subprocess.Popen(
        command + args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        preexec_fn=default_sigint,
    )
    try:
        if interrupt_after is not None:
            try:
                out, err = process.communicate(timeout=interrupt_after)
                return Run(process.returncode, out, err, False)
            except subprocess.TimeoutExpired:
                process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=timeout)
        return Run(process.returncode, out, err, False)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
        return Run(None, out, err, True)


def default_sigint() -> None:
    """Ctrl-C's default in the child: a shell starts background jobs with SIGINT ignored, and
    a child would inherit that, so Python would install no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def judge(run: Run, lost: bool = False, done_right: bool = False) -> tuple[str, str]:
    """(outcome, the line that tells) of a command run."""
    text = run.out + run.err
    if run.timed_out:
        return "hang", "killed at the time limit"
    if "Traceback (most recent call last)" in text:
        return "traceback", last_line(text)
    if lost:
        return "lost", last_line(text) or "data changed or debris left"
    if run.rc == 0:
        return ("done right" if done_right else "silent"), last_line(run.out) or "exit 0"
    lines = [line for line in run.err.splitlines() if line.strip()]
    errors = [line for line in lines if "error" in line.lower()]
    if len(errors) == 1:
        return "refused", errors[0]
    return "traceback", f"exit {run.rc}, {len(lines)} lines on stderr"


def last_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    return lines[-1][:160] if lines else ""


def raises(call: Callable[[], object]) -> tuple[str, str]:
    """Outcome of an API call that must refuse its input."""
    try:
        result = call()
    except (InputError, ValueError) as error:
        text = str(error)
        return (
            ("refused", text.splitlines()[0][:160])
            if "\n" not in text.strip()
            else (
                "traceback",
                "a multi-line message",
            )
        )
    except Exception as error:  # noqa: BLE001 - any other exception is what we count
        return "traceback", f"{type(error).__name__}: {error}"[:160]
    return "silent", f"returned {str(result)[:100]}"


# ---------------------------------------------------------------------------------------------
# Fixtures: copies in a temporary folder.


class Fixtures:
    """Lazily made copies of data and checkpoints under one temporary folder."""

    def __init__(self, tmp: Path, real: Path | None):
        self.tmp = tmp
        self.real = real
        self._made: dict[str, Path] = {}

    def fresh(self, name: str) -> Path:
        """A path under the temporary folder that does not exist yet."""
        path = self.tmp / name
        k = 0
        while path.exists():
            k += 1
            path = self.tmp / f"{name}_{k}"
        return path

    def real_copy(self, n_train: int = 4, n_dev: int = 2) -> Path:
        """A small copy of the real set (train and dev samples)."""
        out = self.fresh("real")
        for split, n in (("train", n_train), ("dev", n_dev)):
            for sample in sorted((self.real / split).iterdir())[:n]:
                shutil.copytree(sample, out / split / sample.name)
        return out

    def checkpoint(self, name: str) -> Path:
        """A copy of a shipped checkpoint."""
        out = self.fresh(name)
        shutil.copytree(CHECKPOINTS / name, out)
        return out

    def bit_rot(self, name: str) -> Path:
        """A copy of a shipped checkpoint with one weight changed (finite: doubled plus 0.5)."""
        out = self.checkpoint(name)
        weights = out / "model.safetensors"
        tensors = load_file(str(weights))
        key = sorted(k for k, v in tensors.items() if v.dtype.kind == "f" and v.size > 1)[0]
        tensors[key] = tensors[key].copy()
        tensors[key].flat[0] = tensors[key].flat[0] * 2 + 0.5
        save_file(tensors, str(weights))
        return out


def edit_demo(sample: Path, edit: Callable[[dict], None]) -> None:
    path = sample / "demo.json"
    demo = json.loads(path.read_text())
    edit(demo)
    path.write_text(json.dumps(demo))


def first_sample(folder: Path, split: str = "train") -> Path:
    return sorted((folder / split).iterdir())[0]


def tree(path: Path) -> list[tuple[str, int]]:
    """What a folder holds (relative names and sizes), to tell whether a run changed it."""
    if not path.exists():
        return []
    return sorted(
        (str(p.relative_to(path)), p.stat().st_size if p.is_file() else -1) for p in path.rglob("*")
    )
