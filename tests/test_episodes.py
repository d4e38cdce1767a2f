"""`rgb2dmp episodes`: success-rate regression of the shipped sim Resnet-DMP, the JSON contract.

The regression episodes use seeds from `episodes.TEST_SEEDS`, disjoint from the sim demos'
scenes (`episodes.SIM_DEMO_SEEDS`) and from the success table's scenes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from rgb2dmp.diagrams import episodes
from rgb2dmp.diagrams.episodes import (
    EVAL_BUSY_SEEDS,
    EVAL_LARGE_SEEDS,
    EVAL_RANDOM_VIEW_SEEDS,
    MAX_TILT_DEG,
    SIM_DEMO_SEEDS,
    TEST_SEEDS,
    VALIDATION_SEEDS,
    BuildAtViewpoint,
    ContactSheet,
    EpisodeSpec,
    ParseSeeds,
    RandomViewpoint,
    RunEpisodes,
    TrainingSeeds,
)
from rgb2dmp.diagrams.station import UnreachableViewpointError
from rgb2dmp.system import dmp

ROOT = Path(__file__).resolve().parents[1]
SIM_RESNET = ROOT / "learned" / "checkpoints" / "unveil_sim_resnet18"
SHIPPED_POLICY = ROOT / "learned" / "checkpoints" / "unveil_sim_side_net"
"""The shipped sim Resnet-DMP with its side network (session 16)."""

REGRESSION_SEEDS = range(7010, 7016)
"""Default viewpoint, white background (the demos' conditions, new scenes)."""
REGRESSION_MIN_SUCCESSES = 6
"""Measured with the shipped policy (session 16, the side network choosing 2 of the 6 sides;
`runs/s16_regression_side.sh`): 6/6, all fractions 1.00 (session 6's two-sided network alone:
6/6, 7015 at 0.87; session 5's: 6/6, session 3's: 5/6)."""

RANDOM_VIEW_SEEDS = range(7020, 7028)
"""Random viewpoints (distance 0.5-1.0 m, tilted), new scenes."""
RANDOM_VIEW_MIN_SUCCESSES = 8
"""Measured with the shipped policy (session 16, 1 side of 8 changed): 8/8, all fractions 1.00
(session 6's network alone: 8/8, 7027 at 0.95; session 5's: 7/8, session 3's: 7/8)."""

BUSY_SEEDS = range(7030, 7036)
"""Busy background (the success table's textures), default viewpoint, new scenes."""
BUSY_MIN_SUCCESSES = 6
"""Measured with the shipped policy (session 16, 1 side of 6 changed): 6/6, all fractions 1.00
(session 6's network alone: 6/6; session 5's: 6/6, session 3's: 4/6)."""


def test_seed_ranges_are_disjoint():
    ranges = [
        *SIM_DEMO_SEEDS,
        EVAL_RANDOM_VIEW_SEEDS,
        EVAL_BUSY_SEEDS,
        TEST_SEEDS,
        VALIDATION_SEEDS,
        EVAL_LARGE_SEEDS,
    ]
    for i, a in enumerate(ranges):
        for b in ranges[i + 1 :]:
            assert not set(a) & set(b), (a, b)
    assert len(EVAL_RANDOM_VIEW_SEEDS) == 27 and len(EVAL_BUSY_SEEDS) == 17
    for seeds in (REGRESSION_SEEDS, RANDOM_VIEW_SEEDS):
        assert set(seeds) <= set(TEST_SEEDS)


def test_parse_seeds():
    assert ParseSeeds("3:7") == range(3, 7)
    assert ParseSeeds("5") == range(5, 6)
    for bad in ("7:3", "3:3", "-1:2", "a:b", "1:2:3", ""):
        with pytest.raises(ValueError, match="--seeds"):
            ParseSeeds(bad)


def test_random_viewpoints_are_seeded_and_in_range():
    draws = [RandomViewpoint(seed) for seed in range(200)]
    assert RandomViewpoint(17) == draws[17]
    assert RandomViewpoint(17, draw=1) != draws[17]
    distances = np.array([d["distance"] for d in draws])
    tilts = np.array([[d["yaw_deg"], d["pitch_deg"]] for d in draws])
    assert distances.min() >= 0.5 and distances.max() <= 1.0
    assert distances.max() - distances.min() > 0.4  # spread over the range
    assert np.abs(tilts).max() <= MAX_TILT_DEG and np.abs(tilts).max() > 0.8 * MAX_TILT_DEG


def test_episode_spec_rejects_bad_values():
    for spec, name in (
        (EpisodeSpec(-1), "seed"),
        (EpisodeSpec(1, viewpoint="left"), "viewpoint"),
        (EpisodeSpec(1, background="black"), "background"),
    ):
        with pytest.raises(ValueError, match=name):
            spec.Validate()
    with pytest.raises(ValueError, match="policy"):
        episodes.EpisodeRunner("no/such/checkpoint")


def test_contact_sheet_frames_success_green_and_failure_red():
    thumbs = [np.full((160, 213, 3), 128, np.uint8) for _ in range(3)]
    records = [
        {"seed": 1, "success": True, "visible_stem_fraction": 1.0},
        {"seed": 2, "success": False, "visible_stem_fraction": 0.1},
        {"seed": 3, "success": True, "visible_stem_fraction": 0.9},
    ]
    sheet = ContactSheet(records, thumbs)
    cell_w, cell_h = 213 + 10, 160 + 10 + 18
    assert sheet.shape == (2 * cell_h, 2 * cell_w, 3)
    np.testing.assert_array_equal(sheet[2, 2], (0, 170, 0))
    np.testing.assert_array_equal(sheet[2, cell_w + 2], (210, 0, 0))
    np.testing.assert_array_equal(sheet[cell_h + 2, 2], (0, 170, 0))
    np.testing.assert_array_equal(sheet[80, 100], (128, 128, 128))


def test_training_seeds_are_refused(tmp_path):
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
    config = json.loads((SIM_RESNET / "config.json").read_text())
    config["train_config"]["data"] = str(data)
    (checkpoint / "config.json").write_text(json.dumps(config))
    seeds, folder = TrainingSeeds(checkpoint)
    assert seeds == {42, 44, 50} and folder == str(data)
    parser = argparse.ArgumentParser()
    episodes.add_arguments(parser)
    args = parser.parse_args(["--policy", str(checkpoint), "--seeds", "40:45", "--json"])
    with pytest.raises(ValueError, match="overlaps the training scenes"):
        episodes.main(args)

    # Several data folders (a pooled training run): all are read; one missing, none is known.
    other = tmp_path / "other"
    (other / "train" / "sim_00000").mkdir(parents=True)
    meta = json.dumps({"meta": {"scene_seed": 7}})
    (other / "train" / "sim_00000" / "demo.json").write_text(meta)
    config["train_config"]["data"] = [str(data), str(other)]
    (checkpoint / "config.json").write_text(json.dumps(config))
    assert TrainingSeeds(checkpoint) == ({7, 42, 44, 50}, f"{data}, {other}")
    config["train_config"]["data"] = [str(data), str(tmp_path / "gone")]
    (checkpoint / "config.json").write_text(json.dumps(config))
    assert TrainingSeeds(checkpoint) == (set(), None)


def test_unreachable_random_viewpoints_are_redrawn_and_other_errors_pass():
    tried = []

    def build(scenario):
        tried.append(scenario.viewpoint.distance)
        if len(tried) < 3:
            raise UnreachableViewpointError("viewpoint (distance=...) is unreachable")
        return "built"

    value, viewpoint = BuildAtViewpoint(EpisodeSpec(5, "random"), build)
    assert value == "built" and viewpoint["draws"] == 3
    assert tried == [RandomViewpoint(5, k)["distance"] for k in range(3)]
    assert viewpoint["distance"] == RandomViewpoint(5, 2)["distance"]
    _, viewpoint = BuildAtViewpoint(EpisodeSpec(5), lambda scenario: None)
    assert viewpoint == {"distance": 0.68, "yaw_deg": 0.0, "pitch_deg": 0.0, "draws": 1}

    def broken(scenario):
        raise ValueError("something else about the viewpoint")

    with pytest.raises(ValueError, match="something else about the viewpoint"):
        BuildAtViewpoint(EpisodeSpec(5, "random"), broken)

    def never(scenario):
        raise UnreachableViewpointError("viewpoint unreachable")

    with pytest.raises(UnreachableViewpointError, match="viewpoint unreachable"):
        BuildAtViewpoint(EpisodeSpec(5, "random"), never)


def test_cli_json_contract_with_the_demonstrator(tmp_path):
    out = tmp_path / "episodes"
    command = [
        sys.executable,
        "-m",
        "rgb2dmp.diagrams.cli",
        "episodes",
        "--task",
        "unveil",
        "--policy",
        "demonstrator-tool",
        "--seeds",
        "7001:7003",
        "--workers",
        "2",
        "--clear-view",
        "--path-scale",
        "1",
        "1.05",
        "--out",
        str(out),
        "--json",
    ]
    run = subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    summary = json.loads(run.stdout.strip().splitlines()[-1])
    assert summary["n"] == 2 and summary["seeds"] == [7001, 7003] and summary["clear_view"]
    assert set(summary["visible_stem_fraction"]) == {"7001", "7002"}
    assert summary["success_rate"] == np.mean([r["success"] for r in summary["episodes"]])
    for record in summary["episodes"]:
        assert record["success"] == (record["visible_stem_fraction"] >= 0.8)
        assert (
            summary["visible_stem_fraction"][str(record["seed"])]
            == (record["visible_stem_fraction"])
        )
        assert record["viewpoint"]["distance"] == 0.68
        # The flags reach the spawned workers; both paths' coverages are reported.
        assert record["clear_view"] and len(record["clear_view_coverage"]) == 2
        assert record["path_scale"] == summary["path_scale"] == [1.0, 1.05]
        assert record["sweep"] == summary["sweep"] == {}
        assert record["mirrored"] == (
            record["clear_view_coverage"][0] > 0.2
            and record["clear_view_coverage"][1] < record["clear_view_coverage"][0]
        )
        for part in ("build", "perception", "simulation", "rendering", "total"):
            assert record["timing"][part] >= 0.0
    # The demonstrator unveils these scenes (measured: 2/2, fractions 1.0; also with the path
    # 5 % taller).
    assert summary["success_rate"] == 1.0
    assert json.loads((out / "episodes.json").read_text()) == summary
    sheet = cv2.imread(str(out / "contact_sheet.png"))
    assert sheet is not None and sheet.shape[1] == 2 * (213 + 10)
    # Success frames are green (BGR on disk).
    np.testing.assert_array_equal(sheet[2, 2], (0, 170, 0))


def test_demonstrator_sweep_changes_are_parsed_checked_and_executed():
    assert episodes.ParseSweep(["radius_ratio=1.3", "end_angle=1"]) == {
        "radius_ratio": 1.3,
        "end_angle": 1.0,
    }
    for bad, match in (
        (["radius_ratio"], "expected FIELD=VALUE"),
        (["radius_ratio=big"], "not a finite number"),
        (["radius_ratio=nan"], "not a finite number"),
        (["end_angle=1", "end_angle=1.1"], "given twice"),
    ):
        with pytest.raises(ValueError, match=match):
            episodes.ParseSweep(bad)
    with pytest.raises(ValueError, match="unknown field"):
        episodes.CheckSweep({"side": -1.0}, True)
    with pytest.raises(ValueError, match="radius_ratio must be in"):
        episodes.CheckSweep({"radius_ratio": 9.0}, True)
    with pytest.raises(ValueError, match="demonstrators only"):
        episodes.CheckSweep({"radius_ratio": 1.3}, False)

    spec = episodes.EpisodeSpec(7001)
    nominal, _ = episodes.EpisodeRunner("demonstrator-tool").Run(spec)
    changed, _ = episodes.EpisodeRunner("demonstrator-tool", sweep={"radius_ratio": 1.2}).Run(spec)
    assert nominal["sweep"] == {} and changed["sweep"] == {"radius_ratio": 1.2}
    w0, w1 = np.asarray(nominal["weights"]), np.asarray(changed["weights"])
    # A shorter sweep from the same start: the path's end moves towards its start.
    (start0, end0), (start1, end1) = (dmp.decode(w, np.array([0.0, 1.0])).T for w in (w0, w1))
    np.testing.assert_allclose(start1, start0, atol=2e-3)
    assert np.linalg.norm(end1 - start0) < np.linalg.norm(end0 - start0) - 0.01


@pytest.mark.parametrize(
    ("seeds", "viewpoint", "background", "min_successes"),
    [
        (REGRESSION_SEEDS, "default", "white", REGRESSION_MIN_SUCCESSES),
        (RANDOM_VIEW_SEEDS, "random", "white", RANDOM_VIEW_MIN_SUCCESSES),
        (BUSY_SEEDS, "default", "busy", BUSY_MIN_SUCCESSES),
    ],
)
def test_shipped_resnet_dmp_success_rate(seeds, viewpoint, background, min_successes):
    records, _ = RunEpisodes(
        SHIPPED_POLICY, seeds, viewpoint=viewpoint, background=background, workers=2, progress=False
    )
    assert all(r["sides"]["chosen"] in (-1, 1) for r in records)  # the side network ran
    successes = sum(r["success"] for r in records)
    fractions = {r["seed"]: round(r["visible_stem_fraction"], 3) for r in records}
    assert successes >= min_successes, fractions
