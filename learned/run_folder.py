"""A training run's folder (``rgb2dmp train``, ``rgb2dmp train-side``, ``rgb2dmp
train-segmenter``): what may be written there, its resume state, its per-epoch loss log and
plot, every file written atomically; and the epoch loop of the side and segmenter trainers
(`run_epochs`) and their command line `main` (`trainer_main`).

Layout of ``out``:
  * ``model.safetensors`` + ``config.json``: the best model so far (written by the trainer).
  * ``losses.csv`` and ``losses.png``: one row per finished epoch, and its plot.
  * ``last/``: the resume state after the last finished epoch: the trainer's model files,
    ``optimizer.safetensors`` and ``state.json`` (written last: it commits the epoch).

A folder that holds any of these is only ever continued by a run of the same settings
(`RunFolder.open`): a run of other settings, or one that asks not to resume, is refused
instead of replacing the model and the log there. A new run that ends before its first epoch is
committed (refused data, an error, Ctrl-C, a diverged first epoch) leaves the folder as it found
it (`RunFolder.opened`); an epoch's files are written together, Ctrl-C held back meanwhile, so an
interrupted run resumes from its last finished epoch.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.figure import Figure
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from tqdm import tqdm

from rgb2dmp.learned.checkpoint import (
    CONFIG_FILE,
    MODEL_FILE,
    flatten_optimizer,
    unflatten_optimizer,
)
from rgb2dmp.learned.config_flags import command_line, config_from_args
from rgb2dmp.system.atomic_files import (
    check_output_folder,
    deferred_interrupt,
    output_folder,
    write_atomic,
    write_text_atomic,
)
from rgb2dmp.system.errors import InputError

__all__ = [
    "CSV_FILE",
    "DIVERGED_LOSS",
    "INTERRUPTED_STATUS",
    "LAST_DIR",
    "PLOT_FILE",
    "Panel",
    "RunFolder",
    "divergence",
    "interrupted",
    "run_epochs",
    "save_tensors_atomic",
    "trainer_main",
]

LAST_DIR = "last"
STATE_FILE = "state.json"
OPTIMIZER_FILE = "optimizer.safetensors"
CSV_FILE = "losses.csv"
PLOT_FILE = "losses.png"
RUN_FILES = (MODEL_FILE, CONFIG_FILE, CSV_FILE, PLOT_FILE, LAST_DIR)
"""What makes a folder a run's (or a checkpoint's): a new run there would replace them."""

DIVERGED_LOSS = 1e6
"""A loss above this (or not finite) means the run has diverged: both trainers' losses are
near 1 or below at chance (normalised image units, a 3-class cross-entropy)."""
INTERRUPTED_STATUS = 130
"""The exit status of a run stopped by Ctrl-C (128 + SIGINT, as a shell reports it)."""


def save_tensors_atomic(
    path: str | Path, tensors: dict[str, torch.Tensor], metadata: dict[str, str] | None = None
) -> None:
    """`write_atomic` of a safetensors file of CPU copies of `tensors`."""
    tensors = {k: v.detach().to("cpu").contiguous() for k, v in tensors.items()}
    write_atomic(path, lambda tmp: save_file(tensors, str(tmp), metadata=metadata))


def divergence(record: dict[str, Any], keys: Sequence[str]) -> str | None:
    """Why an epoch's `record` shows a diverged run (a loss in `keys` not finite or above
    DIVERGED_LOSS), or None. Such an epoch is never the best one, and the run stops."""
    bad = [
        f"{key} {record[key]:.3g}"
        for key in keys
        if not (math.isfinite(record[key]) and abs(record[key]) <= DIVERGED_LOSS)
    ]
    if not bad:
        return None
    return (
        f"diverged at epoch {record['epoch'] + 1}: {', '.join(bad)} (not finite or above "
        f"{DIVERGED_LOSS:.0e}); stopped without saving it (lower the learning rate)"
    )


@dataclass(frozen=True)
class Panel:
    """One plot of ``losses.png``: curves (history key, legend label) over the epochs.

    Attributes:
        ylabel: the y-axis label, units included.
        curves: (history key, legend label) pairs.
        log: a logarithmic y-axis.
    """

    ylabel: str
    curves: tuple[tuple[str, str], ...]
    log: bool = False


class RunFolder:
    """The folder ``out`` of a training run.

    Args:
        out: the folder (created by `open` when a run may start there).
        flag: how the command line names it, for messages (``--out``).
    """

    def __init__(self, out: str | Path, flag: str = "--out"):
        self.out = Path(out)
        self.last = self.out / LAST_DIR
        self.flag = flag

    def open(self, settings: dict[str, Any], *, resume: bool = True) -> dict | None:
        """Checks that a run of `settings` may write into the folder and creates it.

        Args:
            settings: the JSON-able settings a continuation must share (those a resumed run
                may change, such as the number of epochs, left out).
            resume: continue a run there of the same settings (else only a new folder).

        Returns:
            The resume state (`save_state`'s, with ``settings``), or None for a new run.

        Raises:
            InputError: the folder is a file, holds a run and not `resume`, a checkpoint
                without resume state, a run of other settings (naming each: old -> new), or a
                corrupt state.
        """
        check_output_folder(self.out, self.flag)
        present = [name for name in RUN_FILES if (self.out / name).exists()]
        if not present:
            self.out.mkdir(parents=True, exist_ok=True)
            return None
        where = f"{self.flag} {self.out} holds {', '.join(present)}"
        state_file = self.last / STATE_FILE
        if not resume:
            raise InputError(f"{where}; a new run needs an empty or new folder")
        if not state_file.is_file():
            raise InputError(
                f"{where} but no resume state ({LAST_DIR}/{STATE_FILE}); a new run needs an "
                "empty or new folder"
            )
        try:
            state = json.loads(state_file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise InputError(
                f"{self.flag}: resume state {state_file} is corrupt ({error})"
            ) from None
        old = state.get("settings") if isinstance(state, dict) else None
        if not isinstance(old, dict):
            raise InputError(
                f"{self.flag}: resume state {state_file} records no settings (corrupt, or written "
                "by an older rgb2dmp); a new run needs an empty or new folder"
            )
        differ = [
            f"{key} {old.get(key)!r} -> {value!r}"
            for key, value in settings.items()
            if old.get(key) != value
        ]
        differ += [f"{key} {old[key]!r} -> (none)" for key in old if key not in settings]
        if differ:
            raise InputError(
                f"{self.flag} {self.out} holds a run with other settings ({'; '.join(differ)}); "
                "resuming needs the same settings, a new run an empty or new folder"
            )
        return state

    @contextmanager
    def opened(self, settings: dict[str, Any], *, resume: bool = True) -> Iterator[dict | None]:
        """`open` for the block that runs the training. Where a new run's block ends (returning
        or raising) before it committed an epoch (no resume state), the run's files it wrote
        are removed, and the folders made for it (`output_folder`): the folder is as it was.

        Yields:
            `open`'s resume state, or None for a new run.
        """
        with output_folder(self.out, self.flag, keep_empty=False):
            state = self.open(settings, resume=resume)
            try:
                yield state
            finally:
                if state is None and not self.resumable:
                    # `open` found none of RUN_FILES: those there now are this run's.
                    for name in RUN_FILES:
                        path = self.out / name
                        if path.is_dir():
                            shutil.rmtree(path)
                        else:
                            path.unlink(missing_ok=True)

    @property
    def resumable(self) -> bool:
        """Whether the folder holds a resume state (a committed epoch)."""
        return (self.last / STATE_FILE).is_file()

    def stopped_note(self) -> str:
        """Where a stopped run left its resume state (or that it left none), for the line the
        command ends with."""
        if not self.resumable:
            return f"no epoch finished, nothing kept in {self.flag} {self.out}"
        epoch = json.loads((self.last / STATE_FILE).read_text())["epoch"]
        return (
            f"the resume state after epoch {epoch + 1} is in {self.last}; the same command "
            "continues the run"
        )

    def save_state(self, optimizer: torch.optim.Optimizer, state: dict[str, Any]) -> None:
        """Writes ``last/optimizer.safetensors`` and then ``last/state.json`` (which commits
        the epoch); the trainer writes its model files into `last` before."""
        tensors, meta = flatten_optimizer(optimizer)
        save_tensors_atomic(self.last / OPTIMIZER_FILE, tensors)
        text = json.dumps(dict(state, optimizer=meta), indent=1) + "\n"
        write_text_atomic(self.last / STATE_FILE, text)

    def load_optimizer(self, optimizer: torch.optim.Optimizer, state: dict[str, Any]) -> None:
        """Restores `optimizer` from the resume state `open` returned."""
        path = self.last / OPTIMIZER_FILE
        try:
            tensors = load_file(str(path))
        except (OSError, SafetensorError) as error:
            raise InputError(f"{self.flag}: resume state {path} is unreadable ({error})") from None
        optimizer.load_state_dict(unflatten_optimizer(tensors, state["optimizer"]))

    def write_log(
        self, history: list[dict[str, Any]], columns: Sequence[str], panels: Sequence[Panel]
    ) -> None:
        """Writes ``losses.csv`` (`columns` of each history row) and ``losses.png`` (`panels`
        side by side over the 1-based epochs)."""
        text = io.StringIO(newline="")
        writer = csv.DictWriter(text, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(history)
        write_text_atomic(self.out / CSV_FILE, text.getvalue())

        epochs = [row["epoch"] + 1 for row in history]
        fig = Figure(figsize=(5 * len(panels), 4))
        axes = fig.subplots(1, len(panels), squeeze=False)
        for ax, panel in zip(axes[0], panels, strict=True):
            for key, label in panel.curves:
                ax.plot(epochs, [row[key] for row in history], label=label)
            if panel.log:
                ax.set_yscale("log")
            ax.set(xlabel="epoch", ylabel=panel.ylabel)
            ax.legend()
        fig.tight_layout()
        write_atomic(self.out / PLOT_FILE, lambda tmp: fig.savefig(tmp, format="png", dpi=100))


def run_epochs(
    run: RunFolder,
    state: dict | None,
    cfg: Any,
    net: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    *,
    epoch_order: Callable[[int], np.ndarray],
    batch_loss: Callable[[int, int, np.ndarray], torch.Tensor],
    evaluate: Callable[[], dict[str, Any]],
    best_key: str,
    unlogged: str,
    describe: Callable[[dict[str, Any]], str],
    save_best: Callable[[dict[str, Any]], None],
    columns: Sequence[str],
    panels: Sequence[Panel],
    t0: float,
) -> dict[str, Any]:
    """Trains `net` epoch by epoch from `state` (`RunFolder.open`'s; None: a new run) and keeps
    the model of the highest dev figure in the folder.

    Each epoch sets the learning rate (``cfg.lr`` halved every ``cfg.lr_halve_every``
    epochs), steps Adam over the training items in the order `epoch_order` (epoch) draws, in
    batches of ``cfg.batch_size`` whose loss is `batch_loss` (epoch, offset, indices), then
    adds `evaluate` () to the epoch's record. A diverged epoch (`divergence`) is logged and
    stops the run; else the line `describe` (record) is printed, `save_best` (record) is called
    when ``record[best_key]`` is the highest yet, and the log and ``last/`` are written. The
    run stops after ``cfg.epochs``, or after the epoch that overruns ``cfg.max_minutes`` since
    `t0`.

    Args:
        cfg: a trainer's config: epochs, lr, lr_halve_every, batch_size, progress,
            max_minutes and settings().
        unlogged: the record's key left out of the history (a per-class figure).

    Returns:
        best (the kept epoch's record, None if none), diverged (the message, else None).
    """
    history, best, start_epoch = [], None, 0
    if state is not None:
        net.load_state_dict(load_file(str(run.last / MODEL_FILE)))
        run.load_optimizer(optimizer, state)
        history, best, start_epoch = state["history"], state["best"], state["epoch"] + 1
    diverged = None
    for epoch in range(start_epoch, cfg.epochs):
        lr = cfg.lr * 0.5 ** (epoch // cfg.lr_halve_every)
        for group in optimizer.param_groups:
            group["lr"] = lr
        net.train()
        order = epoch_order(epoch)
        losses, t_epoch = [], time.perf_counter()
        batches = range(0, len(order), cfg.batch_size)
        for b in tqdm(batches, desc=f"epoch {epoch + 1}/{cfg.epochs}", disable=not cfg.progress):
            loss = batch_loss(epoch, b, order[b : b + cfg.batch_size])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
        record = {"epoch": epoch, "lr": lr, "train_loss": float(np.mean(losses))}
        record.update(evaluate())
        history.append({k: v for k, v in record.items() if k != unlogged})
        diverged = divergence(record, ("train_loss", "dev_loss"))
        if diverged is not None:
            if run.resumable:  # else nothing of the run is kept (`RunFolder.opened`)
                run.write_log(history, columns, panels)
            print(f"epoch {epoch + 1}: {diverged}", file=sys.stderr, flush=True)
            break
        print(
            f"epoch {epoch + 1}: {describe(record)}, {time.perf_counter() - t_epoch:.0f} s",
            flush=True,
        )
        with deferred_interrupt():  # the epoch's files, all or none
            if best is None or record[best_key] > best[best_key]:
                best = record
                save_best(record)
            run.write_log(history, columns, panels)
            run.last.mkdir(exist_ok=True)
            save_tensors_atomic(run.last / MODEL_FILE, net.state_dict())
            run.save_state(
                optimizer,
                {"settings": cfg.settings(), "epoch": epoch, "history": history, "best": best},
            )
        if cfg.max_minutes and time.perf_counter() - t0 > 60 * cfg.max_minutes:
            print(f"stopping after epoch {epoch + 1}: --max-minutes {cfg.max_minutes}", flush=True)
            break
    return {"best": best, "diverged": diverged}


def trainer_main(
    args: argparse.Namespace,
    config_class: type,
    train: Callable[[Any, str], dict[str, Any]],
    subcommand: str,
) -> int:
    """The `main` of a trainer built on `run_epochs`: runs `train` (config, command line) and
    prints its folder and best epoch as JSON; 1 for a diverged run, `interrupted`'s status for
    one stopped by Ctrl-C, else 0."""
    cfg = config_from_args(config_class, args)
    try:
        summary = train(cfg, command_line(config_class, args, subcommand))
    except KeyboardInterrupt:
        return interrupted(RunFolder(cfg.out), subcommand)
    print(json.dumps({"out": cfg.out, "best": summary["best"]}))
    if summary["diverged"] is not None:
        print(f"rgb2dmp {subcommand}: {summary['diverged']}", file=sys.stderr)
        return 1
    return 0


def interrupted(run: RunFolder, subcommand: str) -> int:
    """Prints the line a run stopped by Ctrl-C ends with (where its resume state is) on stderr;
    returns INTERRUPTED_STATUS."""
    print(f"rgb2dmp {subcommand}: interrupted; {run.stopped_note()}", file=sys.stderr, flush=True)
    return INTERRUPTED_STATUS
