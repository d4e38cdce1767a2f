"""The task registry (`rgb2dmp.diagrams.tasks`): the lanes registered by module path, every
command taking its task's parts from it, a task added through it (tests/fake_task.py) run by
`rgb2dmp episodes`, `generate-demos` and benchmarks/episode.py, and no task named outside the
lanes."""

from __future__ import annotations

import ast
import importlib.util
import json
import os
from pathlib import Path

import numpy as np
import pytest
from fake_task import FakeSample

from rgb2dmp.diagrams import tasks
from rgb2dmp.diagrams.annotate.annotation_task import AnnotationTask
from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes.demos import DemoTask
from rgb2dmp.diagrams.episodes.runner import EpisodeTask
from rgb2dmp.diagrams.station.layout import StationLayout
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def fake_task(monkeypatch):
    """The fake task registered for the test's duration."""
    monkeypatch.setattr(tasks, "TASK_MODULES", dict(tasks.TASK_MODULES))
    tasks.register_task("fake", "fake_task")


def test_the_registry_holds_each_lanes_parts_and_refuses_an_unknown_task():
    assert tasks.task_names() == ("unveil", "grasp")
    for name in tasks.task_names():
        task = tasks.get_task(name)
        assert task.name == task.episodes.name == name
        assert isinstance(task.layout, StationLayout)
        assert isinstance(task.episodes, EpisodeTask)
        assert isinstance(task.demos, DemoTask)
        assert isinstance(task.annotation, AnnotationTask)
        assert isinstance(task.benchmark, tasks.EpisodeBenchmark)
    with pytest.raises(InputError, match=r"^--task must be one of \['unveil', 'grasp'\]; got 'x'$"):
        tasks.get_task("x")


def test_a_registered_name_is_not_taken_over_by_another_module(fake_task):
    tasks.register_task("fake", "fake_task")  # the same again: no change
    assert tasks.task_names() == ("unveil", "grasp", "fake")
    with pytest.raises(ValueError, match="'unveil' is rgb2dmp.diagrams.unveil.lane"):
        tasks.register_task("unveil", "fake_task")
    assert tasks.TASK_MODULES["unveil"] == "rgb2dmp.diagrams.unveil.lane"


def _Refused(capsys, argv) -> str:
    assert cli.main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["episodes", "--task", "unveil", "--policy", "demonstrator-tool", "--seeds", "7000"]
            + ["--target", "mug"],
            "--target is for --task grasp, not --task unveil",
        ),
        (
            ["generate-demos", "--task", "grasp", "--n", "1", "--seed", "120000"]
            + ["--viewpoint", "random"],
            "--viewpoint is for --task unveil, not --task grasp",
        ),
        (
            ["annotate", "--task", "grasp", "--seeds", "120000:120001", "--background", "mixed"],
            "--background is for --task unveil, not --task grasp",
        ),
    ],
)
def test_an_option_of_another_task_is_refused_before_any_work(argv, message, capsys, tmp_path):
    out = tmp_path / "out"
    assert _Refused(capsys, [*argv, "--out", str(out)]).endswith(f"error: {message}")
    assert not out.exists()


def test_a_registered_task_runs_its_episodes_in_spawned_workers(fake_task, tmp_path, capsys):
    argv = ["episodes", "--task", "fake", "--policy", "fake", "--seeds", "4:8", "--workers", "2"]
    assert cli.main([*argv, "--fake-offset", "1", "--json", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert summary["task"] == "fake" and summary["fake_offset"] == 1
    assert [e["success"] for e in summary["episodes"]] == [False, True, False, True]
    # The episodes ran in other processes, which never registered the task: its part travelled.
    assert os.getpid() not in {e["pid"] for e in summary["episodes"]}
    assert not any(e["registered"] for e in summary["episodes"])
    line = _Refused(capsys, [*argv[:5], "--seeds", "4:5", "--viewpoint", "random"])
    assert line.endswith("--viewpoint is for --task unveil, not --task fake")


def test_a_registered_task_collects_its_demos_and_resumes_them(fake_task, tmp_path, capsys):
    out = tmp_path / "demos"
    argv = ["generate-demos", "--task", "fake", "--n", "3", "--seed", "10", "--out", str(out)]
    argv += ["--split", "2,1,0", "--fake-offset", "1"]
    assert cli.main(argv) == 0
    # Slot i tries scenes 10 + i + 3 j and keeps the first odd one.
    samples = list_samples(out, "train") + list_samples(out, "dev")
    assert [p.name for p in samples] == ["sim_00000", "sim_00001", "sim_00002"]
    kept = [(13, [10]), (11, []), (15, [12])]  # (scene seed, scenes rejected) of each slot
    for sample_dir, (scene, rejected) in zip(samples, kept, strict=True):
        sample = load_sample(sample_dir)
        image, path, _, _ = FakeSample(scene)
        assert sample.meta["scene_seed"] == scene and sample.meta["scenes_rejected"] == rejected
        np.testing.assert_array_equal(sample.image, image)
        np.testing.assert_allclose(sample.path_px, path, atol=1e-6)
    settings = json.loads((out / "generation_settings.json").read_text())
    assert settings["task"] == "fake" and settings["fake_offset"] == 1
    assert "viewpoint" not in settings  # another task's option is not this task's setting
    capsys.readouterr()
    assert cli.main(argv) == 0
    assert "3 already complete, 0 to collect" in capsys.readouterr().out
    line = _Refused(capsys, [*argv[:-1], "2"])
    assert "other settings (fake_offset 1 -> 2; " in line
    line = _Refused(capsys, [*argv[:6], "99", "--out", str(tmp_path / "other")])
    assert line.endswith(
        "fake scene seeds lie in [0, 100); --seed 99 --n 3 --max-scenes 3 leave them"
    )


def test_a_resumed_run_skips_the_slots_that_failed_unless_told_to_retry(
    fake_task, tmp_path, capsys
):
    out = tmp_path / "demos"
    argv = ["generate-demos", "--task", "fake", "--n", "3", "--seed", "10", "--out", str(out)]
    argv += ["--split", "2,1,0", "--fake-offset", "1", "--max-scenes", "1"]
    assert cli.main(argv) == 0  # slots 0 and 2 try the even scenes 10 and 12 only: no demo
    assert "slots without a demo: [0, 2]" in capsys.readouterr().out
    record = json.loads((out / "slots_failed.json").read_text())
    assert record["slots"] == [0, 2] and record["settings"]["max_scenes"] == 1
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert "1 already complete, 2 failed before (--retry-failed collects them), 0 to collect" in (
        printed
    )
    summary = json.loads((out / "generation.json").read_text())
    assert summary["slots_failed"] == [0, 2] and summary["skipped_failed_before"] == 2
    assert cli.main([*argv, "--retry-failed"]) == 0
    assert "1 already complete, 2 to collect" in capsys.readouterr().out
    assert json.loads((out / "slots_failed.json").read_text())["slots"] == [0, 2]
    # A record of other settings counts nothing: the same slots of another run are collected.
    other = tmp_path / "other"
    (other).mkdir()
    (other / "slots_failed.json").write_text((out / "slots_failed.json").read_text())
    assert cli.main([*argv[:8], str(other), *argv[9:-1], "3"]) == 0
    assert "0 already complete, 3 to collect" in capsys.readouterr().out
    assert len(list_samples(other, "train") + list_samples(other, "dev")) == 3


def test_the_episode_benchmark_runs_a_registered_task_at_its_defaults(fake_task, capsys):
    spec = importlib.util.spec_from_file_location(
        "episode_benchmark", ROOT / "benchmarks/episode.py"
    )
    benchmark = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(benchmark)
    assert benchmark.main(["--task", "fake", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert result["policy"] == "fake"
    assert [(e["seed"], e["success"]) for e in result["episodes"]] == [(4, True), (5, False)]


def _NamedTasks(path: Path, names: tuple[str, ...]) -> list[str]:
    """Where a file compares a value with a task's name or keys a dict by one."""

    def named(node) -> bool:
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            return any(named(e) for e in node.elts)
        return isinstance(node, ast.Constant) and node.value in names

    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Compare) and any(map(named, [node.left, *node.comparators])):
            found.append(f"{path.relative_to(ROOT)}:{node.lineno} compares with a task name")
        elif isinstance(node, ast.Dict) and any(k is not None and named(k) for k in node.keys):
            found.append(f"{path.relative_to(ROOT)}:{node.lineno} keys a dict by a task name")
        elif isinstance(node, ast.MatchValue) and named(node.value):
            found.append(f"{path.relative_to(ROOT)}:{node.lineno} matches a task name")
    return found


def test_no_code_outside_the_lanes_and_the_registry_tells_the_tasks_by_name():
    lanes = [ROOT / "diagrams" / name for name in ("unveil", "grasp")]
    sources = [
        path
        for folder in ("diagrams", "benchmarks", "learned")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if not any(lane in path.parents for lane in lanes) and path != ROOT / "diagrams/tasks.py"
    ]
    assert len(sources) > 50
    found = [line for path in sources for line in _NamedTasks(path, tasks.task_names())]
    assert found == []


def test_the_scan_finds_a_comparison_a_membership_and_a_dict_key(tmp_path, monkeypatch):
    monkeypatch.setattr(f"{__name__}.ROOT", tmp_path)
    source = tmp_path / "x.py"
    source.write_text(
        'if task == "grasp":\n    pass\nok = name in ("a", "unveil")\nd = {"unveil": 1}\n'
        'ok = task == "grasping"\n'
    )
    assert _NamedTasks(source, ("unveil", "grasp")) == [
        "x.py:1 compares with a task name",
        "x.py:3 compares with a task name",
        "x.py:4 keys a dict by a task name",
    ]
