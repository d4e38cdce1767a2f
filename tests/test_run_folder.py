"""The run folder of `rgb2dmp train` and `train-side`: atomic writes, what it refuses, the
loss log, divergence."""

import math

import pytest
import torch

from rgb2dmp.learned.run_folder import (
    CSV_FILE,
    DIVERGED_LOSS,
    PLOT_FILE,
    Panel,
    RunFolder,
    divergence,
)
from rgb2dmp.system.atomic_files import write_atomic, write_text_atomic
from rgb2dmp.system.errors import InputError


def test_an_atomic_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "losses.csv"
    write_text_atomic(path, "old\n")

    def half_written(tmp):
        tmp.write_text("ne")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomic(path, half_written)
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["losses.csv"]


def test_a_non_finite_or_huge_loss_is_divergence():
    assert (
        divergence({"epoch": 0, "dev_loss": 0.04, "train_loss": DIVERGED_LOSS}, ["dev_loss"])
        is None
    )
    for bad in (math.nan, math.inf, -math.inf, 2.7e29):
        message = divergence(
            {"epoch": 4, "dev_loss": bad, "train_loss": 0.1}, ["train_loss", "dev_loss"]
        )
        assert message.startswith(f"diverged at epoch 5: dev_loss {bad:.3g} (not finite")


def test_a_folder_is_opened_for_a_new_run_or_the_same_settings_only(tmp_path):
    settings = {"lr": 0.001, "data": ["a", "b"]}
    run = RunFolder(tmp_path / "out")
    assert run.open(settings) is None and run.out.is_dir()
    optimizer = torch.optim.Adam([torch.nn.Parameter(torch.zeros(2))])
    run.last.mkdir()
    run.save_state(optimizer, {"settings": settings, "epoch": 0})
    state = run.open(settings)
    assert state["epoch"] == 0
    run.load_optimizer(optimizer, state)
    with pytest.raises(InputError, match=r"other settings \(lr 0.001 -> 0.01; data"):
        run.open({"lr": 0.01, "data": ["a"]})
    with pytest.raises(InputError, match=r"other settings \(seed None -> 1; data \['a', 'b'\] -> "):
        run.open({"lr": 0.001, "seed": 1})
    with pytest.raises(InputError, match="holds last; a new run needs an empty or new folder"):
        run.open(settings, resume=False)
    (run.last / "state.json").write_text("{not json")
    with pytest.raises(InputError, match="state.json is corrupt"):
        run.open(settings)
    (run.last / "state.json").write_text('{"epoch": 3}')
    with pytest.raises(InputError, match="state.json records no settings"):
        run.open(settings)


def test_the_loss_log_writes_its_columns_and_plot(tmp_path):
    run = RunFolder(tmp_path)
    history = [{"epoch": e, "loss": 1.0 / (e + 1), "extra": "x"} for e in range(3)]
    run.write_log(history, ("epoch", "loss"), [Panel("loss", (("loss", "train"),), log=True)])
    assert (tmp_path / CSV_FILE).read_text().splitlines() == [
        "epoch,loss",
        "0,1.0",
        "1,0.5",
        "2,0.3333333333333333",
    ]
    assert (tmp_path / PLOT_FILE).read_bytes()[:4] == b"\x89PNG"
