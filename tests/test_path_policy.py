"""``rgb2dmp episodes --task unveil --policy path:FILE.json``: a fixed pixel path fitted to the
unveil diagram's DMP weights; bad files refused in one line; the shipped mean path of the real
set and the script that writes it."""

import importlib.util
import json

import numpy as np
import pytest
from conftest import ROOT
from policy_fence import Fence

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes.path_policy import N_PATH_POINTS, read_path_policy
from rgb2dmp.diagrams.unveil.demonstrator import N_KERNELS
from rgb2dmp.diagrams.unveil.task import (
    UnveilSpec,
    UnveilTask,
    _BuildUnveil,
    load_unveil_policy,
    unveil_scenario,
)
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample, write_sample

REAL_MEAN_PATH = ROOT / "examples" / "paths" / "real_mean_path.json"


def _decoded_px(weights, n: int) -> np.ndarray:
    return decode(weights, np.linspace(0.0, 1.0, n)).T * [640, 480]


def _file(tmp_path, value, name="path.json"):
    path = tmp_path / name
    path.write_text(value if isinstance(value, str) else json.dumps(value))
    return path


def _arc(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return np.stack([320 + 150 * np.sin(2.5 * s), 150 + 200 * s - 60 * s**2], axis=1)


@pytest.mark.parametrize(
    "points",
    [_arc(100).tolist(), _arc(25).tolist(), [[100, 100], [500, 300]]],
    ids=["smooth 100 points", "smooth 25 points", "2 points"],
)
def test_the_path_fit_reproduces_the_path_within_a_pixel(points, tmp_path):
    policy = read_path_policy(f"path:{_file(tmp_path, points)}", N_KERNELS)
    assert policy.weights.shape == (2, N_KERNELS) and policy.fit_error_px < 1.0
    decoded = _decoded_px(policy.weights, N_PATH_POINTS)
    assert np.abs(decoded - policy.path_px).max() < 1.0
    # The file's points lie at equally spaced phases of the path.
    phases = np.linspace(0.0, 1.0, len(points))
    at_points = decode(policy.weights, phases).T * [640, 480]
    assert np.linalg.norm(at_points - np.asarray(points), axis=1).max() < 1.0


def test_a_path_file_loads_as_the_fixed_weights_of_every_scene(tmp_path):
    name = f"path:{_file(tmp_path, _arc(100).tolist())}"
    policy = load_unveil_policy(name)
    assert policy.name == name and policy.first_side is None and policy.perception is None
    np.testing.assert_array_equal(policy.weights, read_path_policy(name, N_KERNELS).weights)
    (note,) = UnveilTask().check_policy(name, range(1000, 1002))  # no seed refused: blind
    assert "one fixed path of 100 points on every scene" in note


def test_the_path_policy_outputs_its_weights_in_the_unveil_diagram_behind_the_fence(
    monkeypatch,
):
    policy = UnveilTask().load_policy(f"path:{REAL_MEAN_PATH}")
    fence = Fence(monkeypatch)
    unveil, configure = _BuildUnveil(policy, unveil_scenario(UnveilSpec(7000)))
    assert configure is None and unveil.policy.get_name() == "path"
    context = unveil.policy.GetMyContextFromRoot(unveil.CreateContext())
    weights = unveil.policy.GetOutputPort("weights").Eval(context)
    np.testing.assert_array_equal(weights, policy.weights.reshape(-1))
    fence.Check()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such file"),
        ("[[1, 2], [3", "not JSON"),
        ({"path": [[1, 2], [3, 4]]}, "expected a JSON list of at least 2"),
        ([[100, 100]], "expected a JSON list of at least 2"),
        ([[100, 100], [200, 200, 3]], "point 1 is"),
        ([[100, 100], ["200", 200]], "point 1 is"),
        ([[100, 100], [True, 200]], "point 1 is"),
        ("[[100, 100], [NaN, 200]]", "point 1 .* is not in the 640x480 image"),
        ("[[100, 100], [1e999, 200]]", "point 1 .* is not in the 640x480 image"),
        ([[100, 100], [650, 200]], "point 1 .* is not in the 640x480 image"),
        ([[100, -1], [300, 200]], "point 0 .* is not in the 640x480 image"),
        ([[100, 100], [100.2, 100.1]], "start and end are .* px apart"),
        ("[" * 100000, "not JSON"),
        (b"\xff\xfe", "not a UTF-8 JSON file"),
    ],
)
def test_a_bad_path_file_is_one_line_naming_the_policy(content, message, tmp_path, capsys):
    path = tmp_path / "bad.json"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        _file(tmp_path, content, path.name)
    policy = f"path:{path}"
    with pytest.raises(InputError, match=message):
        load_unveil_policy(policy)
    out = tmp_path / "out"
    argv = ["episodes", "--task", "unveil", "--policy", policy, "--seeds", "7000:7001"]
    assert cli.main([*argv, "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"rgb2dmp episodes: error: --policy {policy}")
    assert not out.exists()


def test_a_path_the_dmp_cannot_follow_is_refused(tmp_path):
    zigzag = [[100 + 4 * i, 100 + 300 * (i % 2)] for i in range(60)]
    with pytest.raises(InputError, match="misses the path by"):
        read_path_policy(f"path:{_file(tmp_path, zigzag)}", N_KERNELS)


def _mean_path_script():
    spec = importlib.util.spec_from_file_location("mean_path", ROOT / "benchmarks" / "mean_path.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_mean_path_script_averages_the_paths_point_by_point(tmp_path, capsys):
    image = np.zeros((480, 640, 3), np.uint8)
    a, b = _arc(100), _arc(100)[::-1] + [10.0, 0.0]
    for name, path in (("a", a), ("b", b)):
        write_sample(tmp_path / "data" / "train" / name, image, path)
    write_sample(tmp_path / "data" / "dev" / "c", image, a)
    out = tmp_path / "mean.json"
    script = _mean_path_script()
    argv = ["--data", str(tmp_path / "data"), "--split", "train", "--out", str(out)]
    assert script.main([*argv, "--against", "dev"]) == 0
    mean = np.asarray(json.loads(out.read_text()))
    np.testing.assert_allclose(mean, (a + b) / 2, atol=1e-4)
    rmse = np.sqrt(np.mean(np.sum(((a + b) / 2 - a) ** 2, axis=1)))
    assert f"RMSE to the 1 dev paths: mean {rmse:.1f} px" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="exists"):  # never overwritten
        script.main(argv)


def test_the_shipped_mean_path_is_the_real_train_mean_and_fits_within_a_pixel(real_data):
    paths = np.stack([load_sample(d).path_px for d in list_samples(real_data, "train")])
    shipped = np.asarray(json.loads(REAL_MEAN_PATH.read_text()))
    np.testing.assert_allclose(shipped, paths.mean(axis=0), atol=1e-4)
    policy = read_path_policy(f"path:{REAL_MEAN_PATH}", N_KERNELS)
    assert np.abs(_decoded_px(policy.weights, 100) - shipped).max() < 1.0
