"""The committed lineage scripts (learned/checkpoints/lineage/) run only commands that today's
`rgb2dmp` accepts, and each ends by copying its checkpoint.

Each script runs with a stand-in `rgb2dmp` that records its arguments instead of training; every
recorded command is then parsed by the real subcommand's parser.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shlex
import shutil
import subprocess

import pytest
from conftest import CHECKPOINTS

from rgb2dmp.diagrams.commands.cli import SUBCOMMANDS

LINEAGE = CHECKPOINTS / "lineage"
SHIPPED = sorted(p.name for p in CHECKPOINTS.iterdir() if (p / "model.safetensors").is_file())


def _Calls(script_name: str, tmp_path) -> list[list[str]]:
    """The rgb2dmp commands the script runs, from a copy of the repository's lineage folder."""
    tree = tmp_path / "tree"
    shutil.copytree(LINEAGE, tree / "learned" / "checkpoints" / "lineage")
    fake = tree / ".venv" / "bin" / "rgb2dmp"
    fake.parent.mkdir(parents=True)
    log = tmp_path / "calls.txt"
    fake.write_text(f'#!/bin/bash\nprintf "%q " "$@" >> {log}\necho >> {log}\n')
    fake.chmod(0o755)
    run = subprocess.run(
        ["bash", str(tree / "learned" / "checkpoints" / "lineage" / f"{script_name}.sh")],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        env={**os.environ, "RGB2DMP_REAL_DATA": str(tmp_path / "real")},
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return [shlex.split(line) for line in log.read_text().splitlines() if line.strip()]


def test_every_shipped_checkpoint_has_a_lineage_script():
    assert SHIPPED, "no shipped checkpoints found"
    assert sorted(p.stem for p in LINEAGE.glob("*.sh") if p.stem != "common") == SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_the_lineage_runs_commands_rgb2dmp_accepts_and_ends_with_the_copy(name, tmp_path):
    calls = _Calls(name, tmp_path)
    assert calls, f"{name}.sh ran no rgb2dmp command"
    for argv in calls:
        assert argv[0] in SUBCOMMANDS, argv
        parser = argparse.ArgumentParser(prog=f"rgb2dmp {argv[0]}", exit_on_error=False)
        importlib.import_module(SUBCOMMANDS[argv[0]][0]).add_arguments(parser)
        try:
            parser.parse_args(argv[1:])
        except (argparse.ArgumentError, SystemExit) as error:
            pytest.fail(f"{name}.sh: `rgb2dmp {shlex.join(argv)}` is refused: {error}")
    assert calls[-1][0] == "copy-checkpoint"
    copies = [argv[2] for argv in calls if argv[0] == "copy-checkpoint"]
    assert any(out.endswith(f"/{name}") for out in copies), copies
    # The last copy is the checkpoint itself (a grasp checkpoint's: its segmenter, copied into it).
    assert copies[-1].endswith((f"/{name}", f"/{name}/segmenter")), copies
    assert any(argv[0] in ("train", "train-side") for argv in calls)
