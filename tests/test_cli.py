"""The `rgb2dmp` console command."""

import importlib
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import CHECKPOINTS

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.system.samples import write_sample


def test_help_lists_every_subcommand(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in cli.SUBCOMMANDS:
        assert name in out


def test_unknown_subcommand_is_an_error(capsys):
    assert cli.main(["no-such-command"]) == 2
    assert "no-such-command" in capsys.readouterr().err


def test_console_script_runs_without_importing_torch():
    code = (
        "import sys; from rgb2dmp.diagrams.commands import cli; cli.main(['--help']); "
        "assert 'torch' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_every_subcommand_module_defines_the_interface():
    for module_name, _ in cli.SUBCOMMANDS.values():
        module = importlib.import_module(module_name)
        assert callable(module.add_arguments) and callable(module.main), module_name


def _refused(capsys, argv) -> str:
    """Runs the command, asserts the refusal (exit 2, one stderr line) and returns the line."""
    capsys.readouterr()
    assert cli.main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"rgb2dmp {argv[0]}: error: "), lines[0]
    return lines[0]


@pytest.fixture
def one_sample_set(tmp_path):
    s = np.linspace(0.0, 1.0, 20)
    path = np.stack([300 + 40 * s, 100 + 80 * s], axis=1)
    write_sample(tmp_path / "data" / "dev" / "a", np.full((480, 640, 3), 200, np.uint8), path)
    return tmp_path / "data"


def test_evaluate_refuses_a_missing_folder_or_split(capsys, one_sample_set):
    real = str(CHECKPOINTS / "unveil_real_vimednet")
    line = _refused(capsys, ["evaluate", "--checkpoint", real, "--data", "NOPE", "--splits", "dev"])
    assert "NOPE does not exist" in line
    argv = ["evaluate", "--checkpoint", real, "--data", str(one_sample_set), "--splits", "dve"]
    line = _refused(capsys, argv)
    assert "split 'dve'" in line and "splits there: ['dev']" in line


def test_evaluate_refuses_a_side_checkpoint_by_name(capsys, one_sample_set):
    side = str(CHECKPOINTS / "unveil_sim_side_net")
    line = _refused(capsys, ["evaluate", "--checkpoint", side, "--data", str(one_sample_set)])
    assert "is a side checkpoint (the side network of" in line and "unveil_sim_resnet18" in line


def test_evaluate_refuses_an_input_size_its_weights_were_not_trained_at(
    capsys, one_sample_set, tmp_path
):
    folder = tmp_path / "resized"
    shutil.copytree(CHECKPOINTS / "unveil_real_vimednet", folder)
    config = json.loads((folder / "config.json").read_text())
    (folder / "config.json").write_text(json.dumps(dict(config, input_size=320)))
    argv = ["evaluate", "--checkpoint", str(folder), "--data", str(one_sample_set)]
    assert "input_size 320" in _refused(capsys, argv)


def test_a_sample_outside_the_image_is_refused_by_name(capsys, one_sample_set, tmp_path):
    demo_file = one_sample_set / "dev" / "a" / "demo.json"
    demo = json.loads(demo_file.read_text())
    demo.pop("trajectory_normalized_xy")
    demo["trajectory_px_xy"][-1] = [334250.0, 100.0]
    demo_file.write_text(json.dumps(demo))
    argv = ["show-dataset", str(one_sample_set), "--split", "dev", "--out", str(tmp_path / "g.png")]
    line = _refused(capsys, argv)
    assert f"sample {demo_file.parent}" in line and "outside the 640x480 image" in line
    argv = ["evaluate", "--checkpoint", str(CHECKPOINTS / "unveil_real_vimednet")]
    assert "outside" in _refused(capsys, argv + ["--data", str(one_sample_set)])


def test_an_out_without_png_is_refused(capsys, tmp_path, one_sample_set):
    line = _refused(capsys, ["dmp-demo", "--out", str(tmp_path / "png")])
    assert "ending in .png" in line and not (tmp_path / "png.png").exists()
    argv = ["show-dataset", str(one_sample_set), "--split", "dev", "--out", str(tmp_path / "g")]
    assert "ending in .png" in _refused(capsys, argv)


def test_copy_checkpoint_refuses_an_existing_destination(capsys, tmp_path):
    source = str(CHECKPOINTS / "unveil_real_vimednet")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "config.json").write_text("{}")
    assert "already holds a checkpoint" in _refused(
        capsys, ["copy-checkpoint", source, str(tmp_path / "full")]
    )
    (tmp_path / "empty").mkdir()
    assert "exists" in _refused(capsys, ["copy-checkpoint", source, str(tmp_path / "empty")])
    assert (tmp_path / "full" / "config.json").read_text() == "{}"
    assert list((tmp_path / "empty").iterdir()) == []
    missing = str(tmp_path / "missing")
    assert "does not exist" in _refused(capsys, ["copy-checkpoint", missing, str(tmp_path / "x")])
