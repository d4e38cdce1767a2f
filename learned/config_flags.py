"""Command-line flags derived from a config dataclass's fields (``rgb2dmp train``,
``rgb2dmp train-side``).

Each field is a flag named after it (``batch_size`` -> ``--batch-size``; a bool that defaults
to True -> ``--no-<name>``, which sets it False); its type and default come from the field and
its help, choices and whether it is required from its metadata (`flag`).
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import types
import typing
from collections.abc import Sequence
from typing import Any

__all__ = ["add_config_arguments", "command_line", "config_from_args", "flag"]


def flag(
    help: str,  # noqa: A002 (argparse's name)
    *,
    required: bool = False,
    choices: Sequence[str] | None = None,
    metavar: str | None = None,
) -> dict[str, Any]:
    """The metadata of a config field that is a command-line flag (``field(metadata=...)``)."""
    return {"help": help, "required": required, "choices": choices, "metavar": metavar}


def _option(field: dataclasses.Field) -> str:
    name = field.name.replace("_", "-")
    return f"--no-{name}" if field.default is True else f"--{name}"


def _base_type(annotation) -> tuple[type, bool]:
    """(element type, is a list) of ``T``, ``T | None`` or ``list[T]``."""
    if isinstance(annotation, types.UnionType):
        annotation = next(a for a in typing.get_args(annotation) if a is not type(None))
    if typing.get_origin(annotation) is list:
        return typing.get_args(annotation)[0], True
    return annotation, False


def add_config_arguments(parser: argparse.ArgumentParser, config_class: type) -> None:
    """Adds a flag for every field of the dataclass `config_class` (see the module docstring)."""
    hints = typing.get_type_hints(config_class)
    for field in dataclasses.fields(config_class):
        meta = field.metadata
        kwargs: dict[str, Any] = {"dest": field.name, "help": meta["help"]}
        kind, is_list = _base_type(hints[field.name])
        if kind is bool:
            kwargs["action"] = "store_false" if field.default is True else "store_true"
        else:
            kwargs.update(type=kind, choices=meta["choices"], metavar=meta["metavar"])
            if is_list:
                kwargs["nargs"] = "+"
            if meta["required"]:
                kwargs["required"] = True
            else:
                kwargs["default"] = field.default
                if field.default is not None:
                    kwargs["help"] += " (default: %(default)s)"
        parser.add_argument(_option(field), **kwargs)


def config_from_args(config_class: type, args: argparse.Namespace):
    """The `config_class` instance of parsed flags (`add_config_arguments`)."""
    return config_class(**{f.name: getattr(args, f.name) for f in dataclasses.fields(config_class)})


def command_line(config_class: type, args: argparse.Namespace, subcommand: str) -> str:
    """The ``rgb2dmp <subcommand>`` command with every flag of parsed `args` spelled out (it
    reproduces the run): unset ones (None) and bools at their default left out."""
    parts = ["rgb2dmp", subcommand]
    for field in dataclasses.fields(config_class):
        value = getattr(args, field.name)
        if value is None or (isinstance(value, bool) and value == field.default):
            continue
        parts.append(_option(field))
        if isinstance(value, (list, tuple)):
            parts += [str(v) for v in value]
        elif not isinstance(value, bool):
            parts.append(str(value))
    return shlex.join(parts)
