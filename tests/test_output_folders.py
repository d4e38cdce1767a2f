"""Output folders of the commands: an output path that cannot be a folder is refused in one
line, a refused or failed command leaves no folder it made, and `generate-demos` resumes only
the set its settings made."""

import argparse
import json
import math
import signal
from contextlib import contextmanager

import numpy as np
import pytest
from conftest import CHECKPOINTS
from helpers import refused_line, untrained_checkpoint

from rgb2dmp.diagrams.commands import cli, generate_demos
from rgb2dmp.learned import train_loop
from rgb2dmp.learned.run_folder import RunFolder
from rgb2dmp.system.atomic_files import deferred_interrupt, output_folder
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import write_sample


def _write_demo(sample_dir, seed=0, meta=None):
    rng = np.random.default_rng(seed)
    image = np.full((480, 640, 3), 230, np.uint8)
    image[200:260, 300:360] = rng.integers(0, 255, 3)
    s = np.linspace(0.0, 1.0, 20)
    path = np.stack([300 + 40 * s, 100 + 80 * s + seed], axis=1)
    write_sample(sample_dir, image, path, meta=meta)


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    """A tiny unveil demo set: 4 train and 1 dev samples."""
    root = tmp_path_factory.mktemp("demos")
    for i, split in enumerate(("train", "train", "train", "train", "dev")):
        _write_demo(root / split / f"single_{i:04d}", seed=i)
    return root


# --- the shared helpers --------------------------------------------------------------------


def test_an_output_path_that_is_or_lies_under_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("mine")
    with pytest.raises(InputError, match=r"^--out .*/f is a file; give a folder$"):
        with output_folder(tmp_path / "f", "--out"):
            pass
    with pytest.raises(InputError, match=r"^--out .*/f/sub lies under the file .*/f; give a"):
        with output_folder(tmp_path / "f" / "sub", "--out"):
            pass
    assert (tmp_path / "f").read_text() == "mine"


def test_a_failed_block_removes_the_folders_it_made_empty_and_keeps_the_rest(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with output_folder(tmp_path / "a" / "b", "--out"):
            (tmp_path / "a" / "b" / "train").mkdir(parents=True)
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "there").mkdir()
    with pytest.raises(InputError):
        with output_folder(tmp_path / "there" / "new", "--out"):
            (tmp_path / "there" / "new" / "keep").mkdir(parents=True)
            (tmp_path / "there" / "new" / "keep" / "x.png").write_bytes(b"png")
            raise InputError("refused")
    assert (tmp_path / "there" / "new" / "keep" / "x.png").read_bytes() == b"png"
    with pytest.raises(InputError):
        with output_folder(tmp_path / "there", "--out"):
            raise InputError("refused")
    assert (tmp_path / "there").is_dir()  # it was there before
    with output_folder(tmp_path / "kept", "--out"):
        (tmp_path / "kept").mkdir()
    assert (tmp_path / "kept").is_dir()  # a block that ends keeps its folders by default
    with output_folder(tmp_path / "dropped", "--out", keep_empty=False):
        (tmp_path / "dropped").mkdir()
    assert not (tmp_path / "dropped").exists()


@pytest.fixture
def python_sigint():
    """Python's own Ctrl-C handler for the test: a process started in the background by a
    shell inherits SIGINT ignored, and then no KeyboardInterrupt is raised at all."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_ctrl_c_inside_a_deferred_block_is_raised_at_its_end(python_sigint):
    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            signal.raise_signal(signal.SIGINT)
            done.append("after the signal")
    assert done == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# --- rgb2dmp train ---------------------------------------------------------------------------


def _train_argv(data, out, *extra):
    """A tiny `rgb2dmp train` (VIMEDNet: the smaller network; 2 epochs of 2 steps)."""
    argv = ["train", "--model", "vimednet", "--data", str(data), "--out", str(out)]
    argv += ["--epochs", "2", "--batch-size", "2", "--copies", "1", "--dev-copies", "0"]
    return argv + ["--input-size", "240", "--no-progress", *extra]


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--lr", "inf", "lr must be a finite number > 0; got inf"),
        ("--lr", "nan", "lr must be a finite number > 0; got nan"),
        ("--lr", "-0.001", "lr must be a finite number > 0; got -0.001"),
        ("--max-minutes", "inf", "max_minutes must be a finite number > 0"),
        ("--seed", "-1", "seed must be >= 0; got -1"),
        ("--n-points", "1", "n_points must be >= 2; got 1"),
        ("--dev-copies", "-2", "dev_copies must be >= 0; got -2"),
    ],
)
def test_train_refuses_non_finite_or_negative_numbers_before_making_a_folder(
    demos, tmp_path, capsys, flag, value, message
):
    line = refused_line(capsys, _train_argv(demos, tmp_path / "run", flag, value))
    assert line.startswith(f"rgb2dmp train: error: {message}")
    assert not (tmp_path / "run").exists()


def test_train_refuses_an_out_that_is_a_file(demos, tmp_path, capsys):
    (tmp_path / "run").write_text("mine")
    line = refused_line(capsys, _train_argv(demos, tmp_path / "run"))
    assert line == f"rgb2dmp train: error: --out {tmp_path / 'run'} is a file; give a folder"
    assert (tmp_path / "run").read_text() == "mine"


def test_a_run_diverged_in_its_first_epoch_leaves_the_folder_as_it_found_it(
    demos, tmp_path, monkeypatch, capsys
):
    evaluate = train_loop._evaluate
    monkeypatch.setattr(train_loop, "_evaluate", lambda *a, **k: (math.nan, math.nan))
    assert cli.main(_train_argv(demos, tmp_path / "new" / "run")) == 1
    assert "diverged at epoch 1" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()
    (tmp_path / "empty").mkdir()
    assert cli.main(_train_argv(demos, tmp_path / "empty")) == 1
    assert list((tmp_path / "empty").iterdir()) == []
    # A later run into that folder starts afresh.
    monkeypatch.setattr(train_loop, "_evaluate", evaluate)
    assert cli.main(_train_argv(demos, tmp_path / "empty", "--epochs", "1")) == 0
    assert (tmp_path / "empty" / "last" / "state.json").is_file()


def _stopped_line(capsys, argv) -> str:
    """Runs `rgb2dmp ARGV`, asserts the exit status of Ctrl-C (130) and one stderr line, and
    returns that line."""
    capsys.readouterr()
    assert cli.main(argv) == 130
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def _loss_rows(out):
    return [row.split(",")[:4] for row in (out / "losses.csv").read_text().splitlines()[1:]]


def test_ctrl_c_in_train_leaves_a_resume_state_that_the_same_command_continues(
    demos, tmp_path, monkeypatch, capsys
):
    loss, calls = train_loop.training_loss, []

    def interrupted_in_epoch_2(*args, **kwargs):  # 4 items, batch 2: two steps an epoch
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return loss(*args, **kwargs)

    monkeypatch.setattr(train_loop, "training_loss", interrupted_in_epoch_2)
    out = tmp_path / "stopped"
    assert _stopped_line(capsys, _train_argv(demos, out)) == (
        f"rgb2dmp train: interrupted; the resume state after epoch 1 is in {out / 'last'}; "
        "the same command continues the run"
    )
    first = _loss_rows(out)
    assert len(first) == 1
    monkeypatch.setattr(train_loop, "training_loss", loss)
    assert cli.main(_train_argv(demos, out)) == 0
    assert "resuming" in capsys.readouterr().out
    resumed = _loss_rows(out)
    assert len(resumed) == 2 and resumed[0] == first[0]
    assert json.loads((out / "last" / "state.json").read_text())["epoch"] == 1


def test_ctrl_c_in_the_first_epoch_of_a_new_run_leaves_no_folder(
    demos, tmp_path, monkeypatch, capsys
):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_loop, "training_loss", interrupted)
    out = tmp_path / "run"
    assert _stopped_line(capsys, _train_argv(demos, out)) == (
        f"rgb2dmp train: interrupted; no epoch finished, nothing kept in --out {out}"
    )
    assert not out.exists()


def test_ctrl_c_while_an_epoch_is_saved_keeps_the_epoch_whole(
    demos, tmp_path, monkeypatch, python_sigint
):
    save_state = RunFolder.save_state

    def signalled(self, optimizer, state):  # Ctrl-C between the model files and the state
        signal.raise_signal(signal.SIGINT)
        save_state(self, optimizer, state)

    monkeypatch.setattr(RunFolder, "save_state", signalled)
    out = tmp_path / "run"
    assert cli.main(_train_argv(demos, out)) == 130
    state = json.loads((out / "last" / "state.json").read_text())
    config = json.loads((out / "last" / "config.json").read_text())
    assert state["epoch"] == config["epoch"] == 0
    assert len(_loss_rows(out)) == 1


# --- the other trainers ----------------------------------------------------------------------


def test_train_side_and_train_segmenter_refusals_leave_no_folder(demos, tmp_path, capsys):
    image_only = untrained_checkpoint(tmp_path / "paths")
    out = tmp_path / "new" / "side"
    argv = ["train-side", "--paths", str(image_only), "--data", str(demos), "--out", str(out)]
    assert "not a two-sided (view-conditioned) checkpoint" in refused_line(capsys, argv)
    assert not (tmp_path / "new").exists()
    out = tmp_path / "new" / "segmenter"
    argv = ["train-segmenter", "--data", str(demos), "--out", str(out), "--input-hw", "32", "32"]
    assert "missing sample.json" in refused_line(capsys, argv)
    assert not (tmp_path / "new").exists()
    line = refused_line(capsys, argv[:-3] + ["--lr", "inf"])
    assert line == "rgb2dmp train-segmenter: error: lr must be a finite number > 0; got inf"


# --- evaluate, episodes, vary-grasp-demos ----------------------------------------------------


def test_evaluate_refuses_overlays_that_are_a_file(demos, tmp_path, capsys):
    (tmp_path / "ov").write_text("mine")
    argv = ["evaluate", "--checkpoint", str(CHECKPOINTS / "unveil_real_vimednet")]
    line = refused_line(capsys, argv + ["--data", str(demos), "--overlays", str(tmp_path / "ov")])
    assert line == f"rgb2dmp evaluate: error: --overlays {tmp_path / 'ov'} is a file; give a folder"


def test_episodes_refused_after_the_out_check_leave_no_folder(tmp_path, capsys):
    policy = untrained_checkpoint(tmp_path / "policy")
    (policy / "model.safetensors").write_bytes(b"not safetensors")
    out = tmp_path / "new" / "episodes"
    argv = ["episodes", "--policy", str(policy), "--seeds", "5000:5001", "--out", str(out)]
    capsys.readouterr()
    assert cli.main(argv + ["--no-progress"]) == 2
    assert "not a readable safetensors file" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def test_vary_grasp_demos_refuses_before_making_a_folder(demos, tmp_path, capsys):
    out = tmp_path / "variants"
    argv = ["vary-grasp-demos", "--data", str(demos), "--out", str(out), "--seed", "0"]
    assert "is not a grasp sample" in refused_line(capsys, argv)
    assert not out.exists()
    out.write_text("mine")
    line = refused_line(capsys, argv)
    assert line == f"rgb2dmp vary-grasp-demos: error: --out {out} is a file; give a folder"


# --- generate-demos --------------------------------------------------------------------------


def _generate_args(out, **kw):
    parser = argparse.ArgumentParser()
    generate_demos.add_arguments(parser)
    argv = ["--n", "2", "--seed", "1000", "--out", str(out), "--split", "1,1,0"]
    args = parser.parse_args(argv)
    for name, value in kw.items():
        setattr(args, name, value)
    return args


def _collected(job):
    """What `collect_slot` returns and writes, without simulating: a demo of the slot's seed."""
    scene_seed = job["seed"] + job["slot"]
    _write_demo(job["sample_dir"], seed=job["slot"], meta={"scene_seed": scene_seed})
    timing = dict.fromkeys(("capture", "perception", "simulation", "rendering", "total"), 0.0)
    return {
        "slot": job["slot"],
        "accepted": True,
        "tries": 1,
        "scenes": 1,
        "scene_seed": scene_seed,
        "wall_time": 0.0,
        "episode": dict(timing, simulated=0.0),
    }


@pytest.fixture
def in_process(monkeypatch):
    """generate-demos' slots collected by `_collected` in this process."""

    @contextmanager
    def results(function, jobs, *args, **kwargs):
        yield map(_collected, jobs)

    monkeypatch.setattr(generate_demos, "worker_results", results)


def test_generate_demos_resumes_only_the_settings_its_samples_were_made_with(
    tmp_path, in_process, capsys
):
    out = tmp_path / "sim"
    assert generate_demos.main(_generate_args(out)) == 0
    summary = (out / "generation.json").read_text()
    with pytest.raises(InputError, match=r"other settings \(seed 1000 -> 1010; ") as error:
        generate_demos.main(_generate_args(out, seed=1010))
    assert "\n" not in str(error.value)
    with pytest.raises(InputError, match=r"\(n 2 -> 3; split_counts .*; max_tries 8 -> 6; "):
        generate_demos.main(_generate_args(out, n=3, split="2,1,0", max_tries=6))
    assert (out / "generation.json").read_text() == summary
    capsys.readouterr()
    assert generate_demos.main(_generate_args(out)) == 0
    assert "2 already complete, 0 to collect" in capsys.readouterr().out
    assert json.loads((out / "generation.json").read_text())["seed"] == 1000
    # A finished set of before the settings record: its summary is the record.
    (out / "generation_settings.json").unlink()
    with pytest.raises(InputError, match=r"seed 1000 -> 1010; generation.json\)"):
        generate_demos.main(_generate_args(out, seed=1010))


def test_generate_demos_refuses_a_set_it_did_not_make(tmp_path, in_process):
    real = tmp_path / "real"  # samples without a generation record, like the real demos
    _write_demo(real / "train" / "multi_0001")
    with pytest.raises(InputError, match=r"holds samples \(train/multi_0001, ...\) without a "):
        generate_demos.main(_generate_args(real))
    assert sorted(p.name for p in real.iterdir()) == ["train"]
    out = tmp_path / "sim"
    assert generate_demos.main(_generate_args(out)) == 0
    _write_demo(out / "dev" / "multi_0001")
    with pytest.raises(InputError, match=r"outside this run's 2 slots \(dev/multi_0001\)"):
        generate_demos.main(_generate_args(out))
    (tmp_path / "file").write_text("mine")
    with pytest.raises(InputError, match=r"^--out .*/file is a file; give a folder$"):
        generate_demos.main(_generate_args(tmp_path / "file"))


def test_generate_demos_stopped_before_any_sample_leaves_no_folder(tmp_path, monkeypatch):
    @contextmanager
    def unreachable(*args, **kwargs):
        raise InputError("--ray 10.0.0.1:6379: no Ray cluster answers there")
        yield

    monkeypatch.setattr(generate_demos, "worker_results", unreachable)
    with pytest.raises(InputError, match="no Ray cluster"):
        generate_demos.main(_generate_args(tmp_path / "new" / "sim"))
    assert not (tmp_path / "new").exists()
