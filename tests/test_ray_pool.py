"""``--ray``: episodes and demos as Ray tasks give the local pool's records and files; a task
whose worker is killed is rerun and its scene counted once; without Ray, one clear error line.

The cluster tests need Ray (the ray extra, also in the test extra) and skip
without it. Their cluster has 2 CPUs; its workers find this folder's modules on PYTHONPATH.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes.runner import EpisodeTask, run_episodes
from rgb2dmp.system.sample_sets import list_samples

TESTS = Path(__file__).resolve().parent
UNVEIL_SEEDS = "7000:7004"
"""Four scenes kept for tests and examples; the ground-truth policy needs no checkpoint."""


@dataclass(frozen=True)
class SquareSpec:
    seed: int
    kill_marker: str | None = None


class SquareTask(EpisodeTask):
    """An episode's record is its seed's square; a spec with a kill marker kills its worker
    process the first time it runs (when the marker file is not there yet)."""

    name = "square"
    policies = ("square",)

    def add_arguments(self, group):
        pass

    def specs(self, seeds, args):
        return [SquareSpec(s) for s in seeds]

    def settings(self, args):
        return {}

    def check_policy(self, policy, seeds):
        return []

    def load_policy(self, policy):
        return policy

    def run_episode(self, policy, spec):
        if spec.kill_marker is not None and not os.path.exists(spec.kill_marker):
            Path(spec.kill_marker).touch()
            os.kill(os.getpid(), signal.SIGKILL)
        record = {"seed": spec.seed, "success": spec.seed % 2 == 0, "square": spec.seed**2}
        return record, np.full((48, 64, 3), spec.seed % 256, np.uint8)

    def label(self, record):
        return f"seed {record['seed']}"

    def describe(self, record):
        return f"square {record['square']}"

    def summary_extras(self, records):
        return {}


@pytest.fixture(scope="module")
def cluster():
    """A local Ray cluster of 2 CPUs for the module's tests (ray_results uses it)."""
    ray = pytest.importorskip("ray", reason='needs the ray extra: pip install -e ".[ray]"')
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": str(TESTS)}},
    )
    yield ray
    ray.shutdown()


def _Refused(argv, capsys) -> str:
    assert cli.main(argv) == 2
    return capsys.readouterr().err


def test_without_ray_the_flag_is_one_error_line_naming_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    expected = '--ray needs Ray, an optional extra: pip install -e ".[ray]"\n'
    episodes = ["episodes", "--policy", "demonstrator-tool", "--seeds", "7000:7001"]
    assert _Refused([*episodes, "--ray", "local"], capsys) == (
        f"rgb2dmp episodes: error: {expected}"
    )
    out = tmp_path / "demos"
    demos = ["generate-demos", "--n", "1", "--seed", "1000", "--out", str(out), "--ray", "auto"]
    assert _Refused(demos, capsys) == f"rgb2dmp generate-demos: error: {expected}"
    assert not out.exists()


@pytest.mark.slow
def test_ray_tasks_give_the_local_records_and_a_killed_worker_counts_its_scene_once(
    cluster, tmp_path
):
    task = SquareTask()
    seeds = range(10, 18)
    local, local_thumbs = run_episodes(task, "square", task.specs(seeds, None), progress=False)
    marker = tmp_path / "killed_once"
    specs = [SquareSpec(s, str(marker) if s == 13 else None) for s in seeds]
    finished = []
    records, thumbs = run_episodes(
        task, "square", specs, progress=False, on_record=finished.append, ray_address="local"
    )
    assert marker.exists()  # seed 13's first worker died; the rerun finished it
    assert records == local and sorted(r["seed"] for r in finished) == list(seeds)
    for a, b in zip(thumbs, local_thumbs, strict=True):
        np.testing.assert_array_equal(a, b)


def _Records(out: Path) -> tuple[list[dict], bytes]:
    """An `episodes --out` folder's records without their timing, and its contact sheet."""
    summary = json.loads((out / "episodes.json").read_text())
    records = [{k: v for k, v in r.items() if k != "timing"} for r in summary["episodes"]]
    return records, (out / "contact_sheet.png").read_bytes()


@pytest.mark.slow
def test_four_unveil_episodes_on_ray_equal_the_local_pools(cluster, tmp_path, capsys):
    argv = ["episodes", "--task", "unveil", "--policy", "demonstrator-tool"]
    argv += ["--seeds", UNVEIL_SEEDS, "--workers", "2", "--no-progress"]
    assert cli.main([*argv, "--out", str(tmp_path / "local")]) == 0
    assert cli.main([*argv, "--out", str(tmp_path / "ray"), "--ray", "local"]) == 0
    capsys.readouterr()
    local, ray_ = _Records(tmp_path / "local"), _Records(tmp_path / "ray")
    assert [r["seed"] for r in local[0]] == list(range(7000, 7004))
    assert ray_ == local


def _Files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


@pytest.mark.slow
def test_demos_on_ray_are_the_local_pools_byte_for_byte_and_resume(cluster, tmp_path, capsys):
    argv = ["generate-demos", "--n", "2", "--seed", "1000", "--split", "1,1,0", "--workers", "2"]
    assert cli.main([*argv, "--out", str(tmp_path / "local")]) == 0
    assert cli.main([*argv, "--out", str(tmp_path / "ray"), "--ray", "local"]) == 0
    capsys.readouterr()
    samples = [list_samples(tmp_path / "ray", split) for split in ("train", "dev")]
    assert [len(s) for s in samples] == [1, 1]
    local = {k: v for k, v in _Files(tmp_path / "local").items() if k != "generation.json"}
    ray_ = {k: v for k, v in _Files(tmp_path / "ray").items() if k != "generation.json"}
    assert ray_ == local
    assert cli.main([*argv, "--out", str(tmp_path / "ray"), "--ray", "local"]) == 0
    assert "2 already complete, 0 to collect" in capsys.readouterr().out
