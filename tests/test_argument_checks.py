"""Bad arguments of `rgb2dmp episodes`, `generate-demos`, `vary-grasp-demos`, `train` and
`evaluate` are refused in one line (exit 2) before any work: counts below their minimum, seeds
outside their ranges, Ray addresses that are malformed or answer nothing."""

from __future__ import annotations

import json
import socket
import sys

import numpy as np
import pytest
from conftest import CHECKPOINTS

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes import ray_pool
from rgb2dmp.diagrams.episodes.seeds import (
    SIM_DEMO_SEEDS,
    check_demo_scenes,
    check_training_seeds,
    training_seeds,
)
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import write_sample

SIM_RESNET = CHECKPOINTS / "unveil_sim_resnet18"


def _Refused(capsys, argv) -> str:
    """Runs the command, asserts exit 2 and one stderr line, and returns that line."""
    capsys.readouterr()
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"rgb2dmp {argv[0]}: error: "), lines[0]
    return lines[0]


def _Checkpoint(folder, data, init_from=None):
    """A path checkpoint's config.json (the shipped sim network's) trained on `data`, from the
    weights of `init_from` (None: from scratch)."""
    folder.mkdir(parents=True)
    config = json.loads((SIM_RESNET / "config.json").read_text())
    config["train_config"]["data"] = [str(d) for d in data]
    config.pop("init_from")
    if init_from is not None:
        config["init_from"] = str(init_from)
    (folder / "config.json").write_text(json.dumps(config))
    return folder


def _Demos(folder, seeds):
    """A folder of demo.json files recording `seeds` as their scene seeds."""
    for i, seed in enumerate(seeds):
        (folder / "train" / f"sim_{i:05d}").mkdir(parents=True)
        meta = {"meta": {"scene_seed": seed}}
        (folder / "train" / f"sim_{i:05d}" / "demo.json").write_text(json.dumps(meta))
    return folder


def test_a_shipped_sim_checkpoint_without_its_data_refuses_the_demo_scenes(
    capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)  # its data folders (relative to where it trained) are not here
    argv = ["episodes", "--task", "unveil", "--policy", str(SIM_RESNET), "--seeds", "1000:1001"]
    line = _Refused(capsys, argv)
    assert "--seeds 1000:1001 meets the demo scenes SIM_DEMO_SEEDS [1000, 1429)" in line
    assert "training data of" in line and "not found" in line
    assert check_training_seeds(SIM_RESNET, range(80480, 80482))  # a note: just outside
    with pytest.raises(InputError, match=r"SIM_DEMO_SEEDS \[80000, 80480\)"):
        check_training_seeds(SIM_RESNET, range(80400, 80500))
    assert check_training_seeds(SIM_RESNET, range(8000, 8010)) == [
        f"training data of {SIM_RESNET} not found; seeds not checked against it"
    ]


def test_training_seeds_follow_the_checkpoint_the_run_started_from(tmp_path):
    first = _Checkpoint(tmp_path / "first", [_Demos(tmp_path / "a", [1000, 1001])])
    second = _Checkpoint(tmp_path / "second", [_Demos(tmp_path / "b", [30000])], init_from=first)
    assert training_seeds(second) == ({1000, 1001, 30000}, f"{tmp_path / 'b'}, {tmp_path / 'a'}")
    with pytest.raises(InputError, match=r"overlaps the training scenes .*\[1001\]"):
        check_training_seeds(second, range(1001, 1002))
    assert check_training_seeds(second, range(1002, 1003)) == []  # known: only its own scenes
    gone = _Checkpoint(tmp_path / "third", [tmp_path / "b"], init_from=tmp_path / "gone")
    assert training_seeds(gone) == (set(), None)
    with pytest.raises(InputError, match="meets the demo scenes"):
        check_training_seeds(gone, range(1002, 1003))


def test_generate_demos_refuses_scenes_outside_the_demo_seed_ranges(capsys, tmp_path):
    out = tmp_path / "demos"
    line = _Refused(capsys, ["generate-demos", "--n", "1", "--seed", "5000", "--out", str(out)])
    assert "--seed 5000 --n 1 --max-scenes 3 use [5000, 5003)" in line
    assert "which meet EVAL_RANDOM_VIEW_SEEDS [5000, 5027)" in line
    assert not out.exists()
    # The last slot's last scene (S + 3 N - 1) runs past the range of the 143 default demos.
    line = _Refused(capsys, ["generate-demos", "--n", "144", "--seed", "1000", "--out", str(out)])
    assert "use [1000, 1432), which meet SIM_DEMO_SEEDS [1000, 1429)" in line
    for r in SIM_DEMO_SEEDS:  # every documented set fits its range
        check_demo_scenes("unveil", "SIM_DEMO_SEEDS", range(r.start, r.stop), "a documented set")
    with pytest.raises(InputError, match="must lie in GRASP_DEMO_SEEDS"):
        check_demo_scenes("grasp", "GRASP_DEMO_SEEDS", range(1000, 1003), "--seed 1000")


def test_train_refuses_an_average_from_beyond_the_epochs_and_sizes_the_networks_cannot_take(
    capsys, tmp_path
):
    base = ["train", "--model", "resnet18_dmp", "--data", str(tmp_path / "data")]
    base += ["--out", str(tmp_path / "out")]
    line = _Refused(capsys, [*base, "--epochs", "1", "--average-from", "5"])
    assert "average_from must be an epoch in [1, epochs = 1]" in line and "got 5" in line
    assert "input_size must be >= 16; got 15" in _Refused(capsys, [*base, "--input-size", "15"])
    assert "n_kernels must be >= 2; got 1" in _Refused(capsys, [*base, "--n-kernels", "1"])
    vimednet = ["--model", "vimednet", "--input-size", "239"]
    assert "input_size must be >= 240; got 239" in _Refused(capsys, [*base, *vimednet])
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--batch-size", "0", "--batch-size must be >= 1; got 0"),
        ("--threads", "0", "--threads must be >= 1; got 0"),
        ("--workers", "-1", "--workers must be >= 0; got -1"),
        ("--augment-copies", "-1", "--augment-copies must be >= 0; got -1"),
        ("--seed", "-1", "--seed must be >= 0; got -1"),
    ],
)
def test_evaluate_refuses_counts_below_their_minimum(capsys, tmp_path, option, value, message):
    argv = ["evaluate", "--checkpoint", str(tmp_path / "ckpt"), "--data", str(tmp_path)]
    assert _Refused(capsys, [*argv, option, value]).endswith(message)


EPISODES = ["episodes", "--task", "unveil", "--policy", "demonstrator-camera", "--seeds", "8000"]


@pytest.mark.parametrize("address", ["notanaddress", "host:port", "host:0", "ray://host", ":6379"])
def test_a_malformed_ray_address_is_refused(capsys, address):
    pytest.importorskip("ray")
    line = _Refused(capsys, [*EPISODES, "--ray", address])
    assert line.endswith(
        f"--ray must be HOST:PORT, ray://HOST:PORT, auto or local; got {address!r}"
    )


def test_a_ray_client_address_without_the_client_extra_is_refused(capsys, monkeypatch):
    pytest.importorskip("ray")
    monkeypatch.setitem(sys.modules, "grpc", None)  # import grpc raises ImportError
    line = _Refused(capsys, [*EPISODES, "--ray", "ray://127.0.0.1:10001"])
    assert 'a ray:// address needs the Ray client: pip install "ray[client]"' in line


def _ClosedPort() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_ray_address_where_nothing_listens_is_refused_at_once(capsys, monkeypatch, tmp_path):
    ray = pytest.importorskip("ray")
    monkeypatch.setattr(ray, "init", lambda **kw: pytest.fail("ray.init was reached"))
    address = f"127.0.0.1:{_ClosedPort()}"
    line = _Refused(capsys, [*EPISODES, "--ray", address, "--out", str(tmp_path / "run")])
    assert line.endswith(
        f"--ray {address}: no Ray cluster answers there (Connection refused); start one with "
        "`ray start --head`, or give --ray local"
    )
    assert not (tmp_path / "run").exists()

    def silent(address, timeout):
        raise TimeoutError("timed out")

    monkeypatch.setattr(ray_pool.socket, "create_connection", silent)
    line = _Refused(capsys, [*EPISODES, "--ray", "192.0.2.1:6379"])
    assert f"(no connection within {ray_pool.RAY_CONNECT_TIMEOUT_S:g} s)" in line


def _GraspDemo(sample_dir, meta):
    s = np.linspace(0.0, 1.0, 20)
    path = np.stack([200 + 100 * s, 150 + 50 * s, np.full_like(s, 0.3)], axis=1)
    mask = np.zeros((480, 640), bool)
    mask[200:240, 300:340] = True
    image = np.full((480, 640, 3), 120, np.uint8)
    write_sample(sample_dir, image, path, meta=meta, target_mask=mask)


def test_vary_grasp_demos_refuses_a_sample_without_its_scene_seed(capsys, tmp_path):
    _GraspDemo(tmp_path / "demos" / "train" / "a", {"task": "grasp", "target_kind": "mug"})
    argv = ["vary-grasp-demos", "--data", str(tmp_path / "demos"), "--out", str(tmp_path / "out")]
    argv += ["--seed", "0"]
    line = _Refused(capsys, argv)
    assert f"{tmp_path / 'demos' / 'train' / 'a'}: meta.scene_seed must be" in line
    assert line.endswith("got None")
    assert "--splits must name at least one split" in _Refused(capsys, [*argv, "--splits", ","])
    assert not (tmp_path / "out").exists()
