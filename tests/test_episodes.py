"""`rgb2dmp episodes`: the task seam (a fake task through the runner and the command), the seed
registry, viewpoints, the unveil task, and the shipped policy's success-rate regression.

The regression episodes use seeds from `seeds.TEST_SEEDS`, disjoint from the sim demos' scenes
(`seeds.SIM_DEMO_SEEDS`) and from the success table's scenes.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from dataclasses import asdict, dataclass

import cv2
import numpy as np
import pytest
from conftest import CHECKPOINTS
from thresholds import (
    MOCKUP_RANDOM_VIEW_RATE,
    UNVEIL_BUSY_RATE,
    UNVEIL_RANDOM_VIEW_RATE,
    min_successes,
)

from rgb2dmp.diagrams import tasks
from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes.contact_sheet import contact_sheet
from rgb2dmp.diagrams.episodes.runner import EpisodeError, EpisodeTask, run_episodes, run_summary
from rgb2dmp.diagrams.episodes.seeds import (
    EVAL_BUSY_SEEDS,
    EVAL_LARGE_SEEDS,
    EVAL_RANDOM_VIEW_SEEDS,
    GRASP_CONFIRM_SEEDS,
    GRASP_DEMO_SEEDS,
    GRASP_EVAL_SEEDS,
    GRASP_TEST_SEEDS,
    GRASP_VALIDATION_SEEDS,
    SEGMENTATION_SEEDS,
    SIM_DEMO_SEEDS,
    TEST_SEEDS,
    VALIDATION_SEEDS,
    parse_seeds,
    training_seeds,
)
from rgb2dmp.diagrams.station.viewpoint import (
    MAX_TILT_DEG,
    UnreachableViewpointError,
    build_at_viewpoint,
    random_viewpoint,
)
from rgb2dmp.diagrams.unveil.task import UnveilSpec, UnveilTask, load_unveil_policy
from rgb2dmp.system.errors import InputError

SIM_RESNET = CHECKPOINTS / "unveil_sim_resnet18"
SHIPPED_POLICY = CHECKPOINTS / "unveil_sim_side_net"
"""The shipped sim Resnet-DMP with its side network."""

REGRESSION_SEEDS = range(7010, 7016)
"""Default viewpoint, white background (the demos' conditions, new scenes)."""
REGRESSION_MIN_SUCCESSES = min_successes(len(REGRESSION_SEEDS), UNVEIL_RANDOM_VIEW_RATE)
"""4 of the 6 (`thresholds.min_successes` at the random-view rate, 395/427). The shipped policy
(`rgb2dmp episodes --task unveil --policy learned/checkpoints/unveil_sim_side_net --seeds
7010:7016 --workers 2`) unveils 6/6, all fractions 1.00."""

RANDOM_VIEW_SEEDS = range(7020, 7028)
"""Random viewpoints (distance 0.5-1.0 m, tilted), new scenes."""
RANDOM_VIEW_MIN_SUCCESSES = min_successes(len(RANDOM_VIEW_SEEDS), UNVEIL_RANDOM_VIEW_RATE)
"""5 of the 8 (at 395/427). Measured likewise (``--seeds 7020:7028 --viewpoint random``): 8/8,
all fractions 1.00."""

BUSY_SEEDS = range(7030, 7036)
"""Busy background (the success table's textures), default viewpoint, new scenes."""
BUSY_MIN_SUCCESSES = min_successes(len(BUSY_SEEDS), UNVEIL_BUSY_RATE)
"""4 of the 6 (at the busy rate, 386/417). Measured likewise (``--seeds 7030:7036 --background
busy``): 6/6, all fractions 1.00."""


MOCKUP_SHIPPED_POLICY = CHECKPOINTS / "unveil_mockup_resnet18"
"""The mock-up vine's shipped policy."""

MOCKUP_RANDOM_VIEW_SEEDS = range(7040, 7048)
"""The mock-up vine from random viewpoints, new scenes."""
MOCKUP_MIN_SUCCESSES = min_successes(len(MOCKUP_RANDOM_VIEW_SEEDS), MOCKUP_RANDOM_VIEW_RATE)
"""4 of the 8 (at 67/80). Measured (`rgb2dmp episodes --task unveil --vine mockup --policy
learned/checkpoints/unveil_mockup_resnet18 --viewpoint random --seeds 7040:7048`): 7/8, the
failure 0.44 visible (seed 7044, the camera 0.89 m away)."""


@dataclass(frozen=True)
class ParitySpec:
    seed: int
    offset: int
    raises: int | None = None


class ParityTask(EpisodeTask):
    """A task of a few lines: an episode succeeds when seed + offset is even; its frame is a
    grey image of the seed's value. Policy "parity" or a folder."""

    name = "parity"
    policies = ("parity",)

    def add_arguments(self, group):
        group.add_argument("--parity-offset", type=int, default=0)
        group.add_argument("--parity-raises", type=int, default=None)

    def specs(self, seeds, args):
        if args.parity_offset < 0:
            raise InputError(f"--parity-offset must be >= 0; got {args.parity_offset}")
        raises = getattr(args, "parity_raises", None)
        return [ParitySpec(s, args.parity_offset, raises) for s in seeds]

    def settings(self, args):
        return {"parity_offset": args.parity_offset}

    def check_policy(self, policy, seeds):
        if policy != "parity":
            raise InputError(f"--policy must be 'parity'; got {policy!r}")
        return ["parity policies are not trained"]

    def load_policy(self, policy):
        return {"pid": os.getpid()}

    def run_episode(self, policy, spec):
        if spec.seed == spec.raises:
            raise ZeroDivisionError("a bug in the episode")
        record = {"seed": spec.seed, "success": (spec.seed + spec.offset) % 2 == 0, **policy}
        return record, np.full((48, 64, 3), spec.seed % 256, np.uint8)

    def label(self, record):
        return f"seed {record['seed']}"

    def describe(self, record):
        return f"worker {record['pid']}"

    def summary_extras(self, records):
        return {"workers_used": len({r["pid"] for r in records})}


TASK = tasks.Task("parity", None, ParityTask(), None, None, None)
"""The parity task's registry entry: episodes only (no station, demos or annotation)."""


@pytest.fixture
def parity_task(monkeypatch):
    """The parity task registered (this module's TASK) for the test's duration."""
    monkeypatch.setattr(tasks, "TASK_MODULES", dict(tasks.TASK_MODULES))
    tasks.register_task("parity", __name__)


def test_a_task_of_a_few_lines_runs_in_seed_order_and_is_summarised():
    task = ParityTask()
    specs = task.specs(range(10, 16), argparse.Namespace(parity_offset=1))
    finished = []
    records, thumbs = run_episodes(task, "parity", specs, progress=False, on_record=finished.append)
    assert [r["seed"] for r in records] == [r["seed"] for r in finished] == list(range(10, 16))
    assert [r["success"] for r in records] == [False, True] * 3
    for record, thumb in zip(records, thumbs, strict=True):
        assert thumb.shape == (160, 213, 3) and thumb[0, 0, 0] == record["seed"]
    summary = run_summary(records, {"task": "parity"}, task.summary_extras(records))
    assert (summary["n"], summary["successes"], summary["success_rate"]) == (6, 3, 0.5)
    assert summary["episodes"] == records and summary["workers_used"] == 1
    with pytest.raises(InputError, match="workers"):
        run_episodes(task, "parity", specs, workers=0)
    with pytest.raises(InputError, match="no episodes"):
        run_episodes(task, "parity", [])


@pytest.mark.slow
def test_spawned_workers_load_the_policy_once_each_and_keep_the_seed_order():
    task = ParityTask()
    specs = task.specs(range(10, 20), argparse.Namespace(parity_offset=0))
    records, _ = run_episodes(task, "parity", specs, workers=2, progress=False)
    assert [r["seed"] for r in records] == list(range(10, 20))
    assert os.getpid() not in {r["pid"] for r in records}
    assert len({r["pid"] for r in records}) <= 2


def test_the_command_runs_a_registered_task_and_writes_a_new_folder(parity_task, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["episodes", "--task", "parity", "--policy", "parity", "--seeds", "4:7"]
    assert cli.main([*argv, "--parity-offset", "1", "--out", str(out), "--json"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "note: parity policies are not trained"
    assert lines[2].startswith("seed 4: failure, worker ")
    summary = json.loads(lines[-1])
    assert summary["task"] == "parity" and summary["parity_offset"] == 1
    assert [e["seed"] for e in summary["episodes"]] == [4, 5, 6]
    assert (summary["successes"], summary["n"]) == (1, 3)
    assert json.loads((out / "episodes.json").read_text()) == summary
    finished = (out / "episodes.jsonl").read_text().splitlines()
    assert [json.loads(line) for line in finished] == summary["episodes"]
    sheet = cv2.imread(summary["contact_sheet"])  # BGR: red frames for failures
    assert sheet.shape == (2 * (160 + 28), 2 * (213 + 10), 3)
    np.testing.assert_array_equal(sheet[2, 2], (0, 0, 210))
    np.testing.assert_array_equal(sheet[2, 213 + 12], (0, 170, 0))
    # Nothing is overwritten: the folder now holds the run, so it is refused.
    assert cli.main([*argv, "--out", str(out)]) == 2
    assert "is not empty" in capsys.readouterr().err


def test_an_episode_that_raises_names_its_seed_and_the_finished_records_are_kept(
    parity_task, tmp_path
):
    out = tmp_path / "run"
    argv = ["episodes", "--task", "parity", "--policy", "parity", "--seeds", "4:9"]
    with pytest.raises(EpisodeError, match="seed 6 raised ZeroDivisionError: a bug") as error:
        cli.main([*argv, "--parity-raises", "6", "--out", str(out)])
    assert isinstance(error.value.__cause__, ZeroDivisionError)
    finished = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [r["seed"] for r in finished] == [4, 5]
    assert not (out / "episodes.json").exists()


def _Refused(argv, capsys) -> str:
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("rgb2dmp episodes: error: "), captured.err
    assert "seed " not in captured.out  # no episode ran
    return lines[0]


def test_refused_input_is_one_line_and_exit_2_before_any_episode(parity_task, tmp_path, capsys):
    argv = ["episodes", "--task", "parity", "--policy", "parity"]
    assert "--seeds must be A:B" in _Refused([*argv, "--seeds", "7:3"], capsys)
    assert "--workers must be >= 1" in _Refused([*argv, "--seeds", "1:3", "--workers", "0"], capsys)
    assert "--policy must be" in _Refused(
        ["episodes", "--task", "parity", "--policy", "x", "--seeds", "1"], capsys
    )
    assert "--parity-offset" in _Refused([*argv, "--seeds", "1", "--parity-offset", "-1"], capsys)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    assert "not empty" in _Refused([*argv, "--seeds", "1", "--out", str(tmp_path / "full")], capsys)
    assert (tmp_path / "full" / "keep.txt").read_text() == "mine"
    assert "is a file" in _Refused(
        [*argv, "--seeds", "1", "--out", str(tmp_path / "full" / "keep.txt")], capsys
    )
    (tmp_path / "locked").mkdir(mode=0o500)
    if not os.access(tmp_path / "locked", os.W_OK):  # root may write anywhere
        assert "cannot be written" in _Refused(
            [*argv, "--seeds", "1", "--out", str(tmp_path / "locked" / "run")], capsys
        )
    unveil = ["episodes", "--task", "unveil", "--seeds", "1"]
    assert "checkpoint folder or one of" in _Refused([*unveil, "--policy", "no/such"], capsys)


def test_seed_ranges_are_disjoint():
    ranges = [
        *SIM_DEMO_SEEDS,
        EVAL_RANDOM_VIEW_SEEDS,
        EVAL_BUSY_SEEDS,
        TEST_SEEDS,
        VALIDATION_SEEDS,
        EVAL_LARGE_SEEDS,
        GRASP_DEMO_SEEDS,
        GRASP_VALIDATION_SEEDS,
        GRASP_TEST_SEEDS,
        GRASP_EVAL_SEEDS,
        GRASP_CONFIRM_SEEDS,
        *SEGMENTATION_SEEDS.values(),
    ]
    for i, a in enumerate(ranges):
        for b in ranges[i + 1 :]:
            assert not set(a) & set(b), (a, b)
    assert len(EVAL_RANDOM_VIEW_SEEDS) == 27 and len(EVAL_BUSY_SEEDS) == 17
    assert len(GRASP_EVAL_SEEDS) == len(GRASP_CONFIRM_SEEDS) == 80
    for seeds in (REGRESSION_SEEDS, RANDOM_VIEW_SEEDS, BUSY_SEEDS, MOCKUP_RANDOM_VIEW_SEEDS):
        assert set(seeds) <= set(TEST_SEEDS)


def test_parse_seeds():
    assert parse_seeds("3:7") == range(3, 7)
    assert parse_seeds("5") == range(5, 6)
    for bad in ("7:3", "3:3", "-1:2", "a:b", "1:2:3", ""):
        with pytest.raises(InputError, match="--seeds"):
            parse_seeds(bad)


def test_random_viewpoints_are_seeded_and_in_range():
    draws = [random_viewpoint(seed) for seed in range(200)]
    assert random_viewpoint(17) == draws[17]
    assert random_viewpoint(17, draw=1) != draws[17]
    distances = np.array([d.distance for d in draws])
    tilts = np.array([[d.yaw_deg, d.pitch_deg] for d in draws])
    assert distances.min() >= 0.5 and distances.max() <= 1.0
    assert distances.max() - distances.min() > 0.4  # spread over the range
    assert np.abs(tilts).max() <= MAX_TILT_DEG and np.abs(tilts).max() > 0.8 * MAX_TILT_DEG


def test_unveil_specs_and_policies_are_checked():
    for spec, name in (
        (UnveilSpec(-1), "seed"),
        (UnveilSpec(1, viewpoint="left"), "viewpoint"),
        (UnveilSpec(1, background="black"), "background"),
    ):
        with pytest.raises(InputError, match=name):
            spec.validate()
    with pytest.raises(InputError, match="policy"):
        load_unveil_policy("no/such/checkpoint")
    assert UnveilTask().check_policy("demonstrator-camera", range(3)) == []


def test_contact_sheet_frames_success_green_and_failure_red():
    thumbs = [np.full((160, 213, 3), 128, np.uint8) for _ in range(3)]
    sheet = contact_sheet(["seed 1", "seed 2", "seed 3"], [True, False, True], thumbs)
    cell_w, cell_h = 213 + 10, 160 + 10 + 18
    assert sheet.shape == (2 * cell_h, 2 * cell_w, 3)
    np.testing.assert_array_equal(sheet[2, 2], (0, 170, 0))
    np.testing.assert_array_equal(sheet[2, cell_w + 2], (210, 0, 0))
    np.testing.assert_array_equal(sheet[cell_h + 2, 2], (0, 170, 0))
    np.testing.assert_array_equal(sheet[80, 100], (128, 128, 128))
    with pytest.raises(ValueError, match="one length"):
        contact_sheet(["seed 1"], [True, False], thumbs[:2])


def test_training_seeds_are_refused(tmp_path, capsys):
    data = tmp_path / "data"
    sample = data / "train" / "sim_00000"
    sample.mkdir(parents=True)
    (sample / "demo.json").write_text(json.dumps({"meta": {"scene_seed": 42}}))
    (data / "dev" / "sim_00001").mkdir(parents=True)
    (data / "dev" / "sim_00001" / "demo.json").write_text(
        json.dumps({"meta": {"scene_seed": 50, "scenes_rejected": [44]}})
    )
    checkpoint = tmp_path / "ckpt"
    checkpoint.mkdir()
    (checkpoint / "model.safetensors").symlink_to(SIM_RESNET / "model.safetensors")
    config = json.loads((SIM_RESNET / "config.json").read_text())
    config["train_config"]["data"] = str(data)
    config.pop("init_from")  # from scratch: its data hold all its training scenes
    (checkpoint / "config.json").write_text(json.dumps(config))
    seeds, folder = training_seeds(checkpoint)
    assert seeds == {42, 44, 50} and folder == str(data)
    argv = ["episodes", "--policy", str(checkpoint), "--seeds", "40:45", "--json"]
    assert "overlaps the training scenes" in _Refused(argv, capsys)

    # Several data folders (a pooled training run): all are read; one missing, none is known.
    other = tmp_path / "other"
    (other / "train" / "sim_00000").mkdir(parents=True)
    meta = json.dumps({"meta": {"scene_seed": 7}})
    (other / "train" / "sim_00000" / "demo.json").write_text(meta)
    config["train_config"]["data"] = [str(data), str(other)]
    (checkpoint / "config.json").write_text(json.dumps(config))
    assert training_seeds(checkpoint) == ({7, 42, 44, 50}, f"{data}, {other}")
    config["train_config"]["data"] = [str(data), str(tmp_path / "gone")]
    (checkpoint / "config.json").write_text(json.dumps(config))
    assert training_seeds(checkpoint) == (set(), None)
    assert UnveilTask().check_policy(str(checkpoint), range(40, 45)) == [
        f"training data of {checkpoint} not found; seeds not checked against it"
    ]


def test_unreachable_random_viewpoints_are_redrawn_and_other_errors_pass():
    tried = []

    def build(viewpoint):
        tried.append(viewpoint.distance)
        if len(tried) < 3:
            raise UnreachableViewpointError("viewpoint (distance=...) is unreachable")
        return "built"

    value, viewpoint = build_at_viewpoint(5, "random", build)
    assert value == "built" and viewpoint["draws"] == 3
    assert tried == [random_viewpoint(5, k).distance for k in range(3)]
    assert viewpoint == {**asdict(random_viewpoint(5, 2)), "draws": 3}
    _, viewpoint = build_at_viewpoint(5, "default", lambda viewpoint: None)
    assert viewpoint == {"distance": 0.68, "yaw_deg": 0.0, "pitch_deg": 0.0, "draws": 1}

    def broken(viewpoint):
        raise ValueError("something else about the viewpoint")

    with pytest.raises(ValueError, match="something else about the viewpoint"):
        build_at_viewpoint(5, "random", broken)

    def never(viewpoint):
        raise UnreachableViewpointError("viewpoint unreachable")

    with pytest.raises(UnreachableViewpointError, match="viewpoint unreachable"):
        build_at_viewpoint(5, "random", never)
    with pytest.raises(InputError, match="viewpoint must be one of"):
        build_at_viewpoint(5, "left", never)


@pytest.mark.slow
def test_cli_json_contract_with_the_demonstrator(tmp_path):
    out = tmp_path / "episodes"
    command = [
        sys.executable,
        "-m",
        "rgb2dmp.diagrams.commands.cli",
        "episodes",
        "--task",
        "unveil",
        "--policy",
        "demonstrator-tool",
        "--seeds",
        "7001:7003",
        "--workers",
        "2",
        "--out",
        str(out),
        "--json",
    ]
    run = subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    summary = json.loads(run.stdout.strip().splitlines()[-1])
    assert summary["n"] == 2 and summary["seeds"] == [7001, 7003]
    assert summary["viewpoint"] == "default" and summary["background"] == "white"
    assert set(summary["visible_stem_fraction"]) == {"7001", "7002"}
    assert summary["success_rate"] == np.mean([r["success"] for r in summary["episodes"]])
    for record in summary["episodes"]:
        assert record["success"] == (record["visible_stem_fraction"] >= 0.8)
        assert (
            summary["visible_stem_fraction"][str(record["seed"])]
            == (record["visible_stem_fraction"])
        )
        assert record["viewpoint"]["distance"] == 0.68 and record["sides"] is None
        assert np.asarray(record["weights"]).shape == (2, 10)
        for part in ("build", "perception", "simulation", "rendering", "total"):
            assert record["timing"][part] >= 0.0
    # The demonstrator unveils these scenes (measured by this command: 2/2, fractions 1.0).
    assert summary["success_rate"] == 1.0
    assert json.loads((out / "episodes.json").read_text()) == summary
    sheet = cv2.imread(str(out / "contact_sheet.png"))
    assert sheet is not None and sheet.shape[1] == 2 * (213 + 10)
    # Success frames are green (BGR on disk).
    np.testing.assert_array_equal(sheet[2, 2], (0, 170, 0))


@pytest.mark.slow
@pytest.mark.parametrize(
    ("seeds", "viewpoint", "background", "min_successes"),
    [
        (REGRESSION_SEEDS, "default", "white", REGRESSION_MIN_SUCCESSES),
        (RANDOM_VIEW_SEEDS, "random", "white", RANDOM_VIEW_MIN_SUCCESSES),
        (BUSY_SEEDS, "default", "busy", BUSY_MIN_SUCCESSES),
    ],
)
def test_shipped_resnet_dmp_success_rate(seeds, viewpoint, background, min_successes):
    task = UnveilTask()
    args = argparse.Namespace(
        viewpoint=viewpoint, background=background, vine="sparse", background_images=None
    )
    specs = task.specs(seeds, args)
    records, _ = run_episodes(task, str(SHIPPED_POLICY), specs, workers=2, progress=False)
    assert all(r["sides"]["chosen"] in (-1, 1) for r in records)  # the side network ran
    successes = sum(r["success"] for r in records)
    fractions = {r["seed"]: round(r["visible_stem_fraction"], 3) for r in records}
    assert successes >= min_successes, fractions


@pytest.mark.slow
def test_the_mockups_shipped_policy_success_rate_from_random_viewpoints():
    task = UnveilTask()
    args = argparse.Namespace(
        viewpoint="random", background="white", vine="mockup", background_images=None
    )
    specs = task.specs(MOCKUP_RANDOM_VIEW_SEEDS, args)
    records, _ = run_episodes(task, str(MOCKUP_SHIPPED_POLICY), specs, workers=2, progress=False)
    successes = sum(r["success"] for r in records)
    fractions = {r["seed"]: round(r["visible_stem_fraction"], 3) for r in records}
    assert successes >= MOCKUP_MIN_SUCCESSES, fractions
