"""What ``rgb2dmp annotate`` needs of a task: its options and the `Annotation` to serve.

The command (`rgb2dmp.diagrams.commands.annotate`) owns the options every task shares
(``--task``, ``--seeds`` or ``--images``, ``--out``, ``--split``, ``--port``), the server and
the worker thread (`rgb2dmp.diagrams.annotate.server.OneThread`); a task's `AnnotationTask`
adds its own options, checks the arguments it is run with and makes the scenes:

    annotation.check_arguments(args)
    made = run(annotation.make_annotation, args, seeds, args.out, args.split)  # on OneThread
"""

from __future__ import annotations

import abc
import argparse
from pathlib import Path

from rgb2dmp.diagrams.annotate.annotation import Annotation

__all__ = ["AnnotationTask"]


class AnnotationTask(abc.ABC):
    """A task's part of ``rgb2dmp annotate``."""

    @abc.abstractmethod
    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        """Adds the task's own options of annotate (read back by `make_annotation`)."""

    @abc.abstractmethod
    def check_arguments(self, args: argparse.Namespace) -> None:
        """Refuses arguments the task cannot run with (e.g. ``--images`` for a task whose
        samples need what one's own images lack, an option that is for ``--seeds`` only),
        before anything is made.

        Raises:
            InputError: naming the argument and what the task takes instead.
        """

    @abc.abstractmethod
    def make_annotation(
        self, args: argparse.Namespace, seeds: range | None, out: Path, split: str
    ) -> Annotation:
        """The scenes to serve; called on the annotation's worker thread (it may build Drake
        objects and a Meshcat, which answer only the thread that made them).

        Args:
            args: the parsed arguments (the task's own options among them).
            seeds: the simulated scenes' seeds (``--seeds``); None for ``--images``.
            out: the dataset folder DIR.
            split: the split stored into.

        Raises:
            InputError: seeds a person may not annotate
                (`rgb2dmp.diagrams.episodes.seeds.check_person_scenes`), a bad option value.
        """
