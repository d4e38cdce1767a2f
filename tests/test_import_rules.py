"""The import rules of DEVELOPERS.md, read from the source (every import, at module level or
inside a function): system <- learned <- diagrams; within diagrams, the shared folders never
import a task's lane, the lanes never import each other, and nothing imports the commands."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIRS = {
    "system": "system",
    "learned": "learned",
    "diagrams": "diagrams",
    "models": "models",
}
LANES = ("unveil", "grasp")
"""The task lanes under diagrams/."""
SHARED = ("station", "episodes", "annotate")
"""The machinery under diagrams/ that every lane uses."""


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["rgb2dmp", *parts])


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in a file, relative ones resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = _module_name(path).rsplit(".", 0 if path.name == "__init__.py" else 1)[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            # `from rgb2dmp.diagrams import grasp` imports a submodule.
            folder = (
                ROOT.joinpath(*module.split(".")[1:]) if module.startswith("rgb2dmp.") else None
            )
            if folder is not None and folder.is_dir():
                found += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
    return found


def _sources() -> list[Path]:
    return sorted(p for folder in PACKAGE_DIRS for p in (ROOT / folder).rglob("*.py"))


def _part(module: str) -> str | None:
    """The layer or folder a project module belongs to: "system", "learned", "diagrams.grasp",
    "diagrams.tasks", ...; None for modules outside the project."""
    parts = module.split(".")
    if parts[0] != "rgb2dmp" or len(parts) < 2:
        return None
    if parts[1] != "diagrams" or len(parts) < 3:
        return parts[1]
    return f"diagrams.{parts[2]}"


def _allowed(source: str, target: str) -> bool:
    """Whether a module of part `source` may import one of part `target`."""
    layer = {"system": 0, "models": 0, "learned": 1}
    s_layer = layer.get(source, 2)
    t_layer = layer.get(target, 2)
    if t_layer > s_layer:
        return False
    if s_layer < 2 or t_layer < 2 or source == target or "diagrams" in (source, target):
        return True
    s, t = source.split(".", 1)[1], target.split(".", 1)[1]
    if t == "commands":
        return False  # the commands are the top: nothing imports them
    if t in LANES:
        return s == "commands"  # only the commands may name a lane; lanes never each other
    if s in SHARED and t not in SHARED and t != "tasks":
        return False
    return True


def _violations() -> list[str]:
    found = []
    for path in _sources():
        source = _part(_module_name(path))
        for line, module in _imports(path):
            if module.split(".")[0] in ("torch", "torchvision") and source == "system":
                found.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
                continue
            target = _part(module)
            if target is None or target == source:
                continue
            if not _allowed(source, target):
                found.append(f"{path.relative_to(ROOT)}:{line} ({source}) imports {module}")
    return sorted(set(found))


def test_imports_run_one_way_and_the_lanes_stay_apart():
    assert _violations() == []


@pytest.mark.parametrize(
    "source, target, allowed",
    [
        ("system", "learned", False),
        ("learned", "diagrams.station", False),
        ("diagrams.grasp", "diagrams.unveil", False),
        ("diagrams.station", "diagrams.grasp", False),
        ("diagrams.episodes", "diagrams.commands", False),
        ("diagrams.grasp", "diagrams.station", True),
        ("diagrams.commands", "diagrams.grasp", True),
        ("diagrams.station", "diagrams.tasks", True),
    ],
)
def test_the_import_rule_tells_upward_and_sideways_arrows(source, target, allowed):
    assert _allowed(source, target) is allowed
