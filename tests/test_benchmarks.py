"""benchmarks/ scripts whose logic is more than printing: their input checks and analyses
(the episodes they run are exercised by their use, learned/checkpoints/README.md)."""

import importlib.util
import json
from pathlib import Path

import pytest
from conftest import ROOT

from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_stats import exact_sign_test_p

BENCHMARKS = ROOT / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def compare_policies():
    return _load("compare_policies")


def _episodes(path: Path, policy: str, successes: dict[int, bool], **settings) -> str:
    run = {"task": "unveil", "policy": policy, "viewpoint": "random", "background": "white"}
    run.update(settings)
    run["episodes"] = [{"seed": s, "success": ok} for s, ok in successes.items()]
    path.write_text(json.dumps(run))
    return str(path)


def test_paired_counts_pool_over_files(compare_policies, tmp_path, capsys):
    a1 = _episodes(tmp_path / "a1.json", "A", {1: True, 2: True, 3: False, 4: True})
    b1 = _episodes(tmp_path / "b1.json", "B", {1: True, 2: False, 3: True, 4: False})
    a2 = _episodes(tmp_path / "a2.json", "A", {9: True}, background="busy")
    b2 = _episodes(tmp_path / "b2.json", "B", {9: False}, background="busy")
    assert compare_policies.main(["--a", a1, a2, "--b", b1, b2, "--json"]) == 0
    result = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert result["pairs"][0]["only_a_seeds"] == [2, 4] and result["pairs"][0]["only_b_seeds"] == [
        3
    ]
    assert (result["n"], result["successes_a"], result["successes_b"]) == (5, 4, 2)
    assert (result["only_a"], result["only_b"]) == (3, 1)
    assert result["p_value"] == pytest.approx(exact_sign_test_p(3, 1))


def test_each_pair_is_named_by_the_settings_its_records_hold(compare_policies, tmp_path, capsys):
    grasp = {"task": "grasp", "clutter": "dense", "shapes": "unseen"}
    a = _episodes(tmp_path / "a.json", "A", {1: True}, viewpoint=None, background=None, **grasp)
    b = _episodes(tmp_path / "b.json", "B", {1: False}, viewpoint=None, background=None, **grasp)
    assert compare_policies.main(["--a", a, "--b", b]) == 0
    line = capsys.readouterr().out.splitlines()[2]
    assert line.startswith(f"grasp task, dense clutter, unseen shapes ({a}): 1 scenes"), line


def test_records_of_other_scenes_are_not_compared(compare_policies, tmp_path):
    a = _episodes(tmp_path / "a.json", "A", {1: True, 2: True})
    with pytest.raises(SystemExit, match="background"):
        compare_policies.main(
            [
                "--a",
                a,
                "--b",
                _episodes(tmp_path / "b.json", "B", {1: True, 2: True}, background="busy"),
            ]
        )
    with pytest.raises(SystemExit, match="other seeds"):
        compare_policies.main(
            ["--a", a, "--b", _episodes(tmp_path / "c.json", "B", {1: True, 3: True})]
        )
    with pytest.raises(SystemExit, match="give pairs"):
        compare_policies.main(["--a", a, a, "--b", a])
    bad = tmp_path / "bad.json"
    bad.write_text("[]")
    with pytest.raises(SystemExit, match="bad.json is not an episodes.json"):
        compare_policies.main(["--a", a, "--b", str(bad)])


@pytest.fixture(scope="module")
def compare_rmse():
    return _load("compare_rmse")


def _evaluation(path, checkpoint, rmse, raw, seed=0, copies=100):
    """An `evaluate --json` output as printed: a table, then the JSON object's line."""
    samples = [
        {"name": f"dev/s{i}", "rmse_px": r, "raw_rmse_px": q}
        for i, (r, q) in enumerate(zip(rmse, raw, strict=True))
    ]
    result = {
        "checkpoint": checkpoint,
        "data": "data/real",
        "augment_copies": copies,
        "seed": seed,
        "first_try_only": False,
        "splits": {"dev": {"samples": samples}},
    }
    path.write_text("split  n  RMSE\n-----\n" + json.dumps(result) + "\n")
    return str(path)


def test_paired_rmse_differences(compare_rmse, tmp_path, capsys):
    a = _evaluation(tmp_path / "a.txt", "A", [10.0, 12.0, 30.0, 8.0], [11.0, 12.0, 20.0, 9.0])
    b = _evaluation(tmp_path / "b.txt", "B", [20.0, 25.0, 28.0, 19.0], [11.0, 13.0, 21.0, 9.0])
    png = tmp_path / "paired.png"
    assert compare_rmse.main(["--a", a, "--b", b, "--json", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    dev = json.loads(capsys.readouterr().out.splitlines()[-1])["splits"]["dev"]
    protocol, raw = dev["protocol"], dev["raw"]
    assert dev["n_samples"] == 4
    assert protocol["mean_difference_px"] == pytest.approx(-8.0)
    assert protocol["mean_a_px"] - protocol["mean_b_px"] == pytest.approx(-8.0)
    low, high = protocol["difference_ci95_px"]
    assert low < -8.0 < high < 0.0  # A lower on 3 of 4, by 10-13 px, B lower on one by 2
    assert (protocol["lower_a"], protocol["lower_b"]) == (3, 1)
    assert protocol["sign_test_p"] == pytest.approx(exact_sign_test_p(3, 1))
    # Ties count for neither side.
    assert (raw["lower_a"], raw["lower_b"]) == (2, 0)


def test_evaluations_of_other_protocols_or_samples_are_not_compared(compare_rmse, tmp_path):
    a = _evaluation(tmp_path / "a.txt", "A", [1.0, 2.0], [1.0, 2.0])
    b = _evaluation(tmp_path / "b.txt", "B", [1.0, 2.0], [1.0, 2.0], seed=3)
    with pytest.raises(SystemExit, match="differ in .*seed"):
        compare_rmse.main(["--a", a, "--b", b])
    c = _evaluation(tmp_path / "c.txt", "C", [1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    with pytest.raises(SystemExit, match="other samples .*dev/s2"):
        compare_rmse.main(["--a", a, "--b", c])
    bad = tmp_path / "bad.txt"
    bad.write_text("a table and no JSON\n")
    with pytest.raises(SystemExit, match="bad.txt is not an `rgb2dmp evaluate --json` output"):
        compare_rmse.main(["--a", str(bad), "--b", b])


@pytest.mark.parametrize("flag, value", [("--repeats", "0"), ("--train-steps", "-1")])
def test_perception_benchmark_refuses_counts_that_time_nothing(flag, value, monkeypatch, capsys):
    perception = _load("perception")
    monkeypatch.setattr("sys.argv", ["perception.py", flag, value])
    with pytest.raises(SystemExit):
        perception.main()
    assert f"{flag} must be >=" in capsys.readouterr().err


def test_compare_policies_refuses_runs_in_different_vines(compare_policies, tmp_path):
    a = _episodes(tmp_path / "a.json", "A", {1: True, 2: True})
    b = _episodes(tmp_path / "b.json", "B", {1: True, 2: False}, vine="mockup")
    assert compare_policies.read_run(a)["settings"]["vine"] == "sparse"
    with pytest.raises(SystemExit, match="vine"):
        compare_policies.main(["--a", a, "--b", b])


def test_compare_policies_refuses_grasp_runs_in_different_clutters_or_shapes(
    compare_policies, tmp_path
):
    a = _episodes(tmp_path / "a.json", "A", {1: True, 2: True}, task="grasp")
    dense = _episodes(tmp_path / "b.json", "B", {1: True, 2: False}, task="grasp", clutter="dense")
    unseen = _episodes(
        tmp_path / "c.json", "B", {1: True}, task="grasp", clutter="dense", shapes="unseen"
    )
    assert compare_policies.read_run(a)["settings"]["clutter"] == "sparse"
    with pytest.raises(SystemExit, match="clutter"):
        compare_policies.main(["--a", a, "--b", dense])
    with pytest.raises(SystemExit, match="shapes"):
        compare_policies.main(["--a", dense, "--b", unseen])


def test_episode_benchmark_sets_a_task_option_and_refuses_an_unknown_one():
    from rgb2dmp.diagrams.tasks import get_task

    episode = _load("episode")
    task = get_task("unveil")
    assert callable(episode._episode_runner(task, "demonstrator-tool", 1, ["vine=mockup"]))
    with pytest.raises(InputError, match="--set expects NAME=VALUE with NAME one of"):
        episode._episode_runner(task, "demonstrator-tool", 1, ["colour=red"])
    with pytest.raises(InputError, match="vine"):
        episode._episode_runner(task, "demonstrator-tool", 1, ["vine=bogus"])
