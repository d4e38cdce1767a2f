"""The unveil task of `rgb2dmp episodes`: its scenes, its policies and its success metric.

One episode per scene seed: the scene is generated from the seed (`unveil_scenario`), the camera
arm holds the camera at the viewpoint (`rgb2dmp.diagrams.station.viewpoint`), the policy sees the
camera image once and the tool arm executes its DMP (`rgb2dmp.diagrams.unveil.episode`); the
success is
the target stem's visible fraction from the camera at the end (`rgb2dmp.diagrams.unveil.success`).

Policies (``--policy``):
    CKPT_DIR: a Resnet-DMP or VIMEDNet checkpoint folder, or a side checkpoint
        (`rgb2dmp.learned.perception.DmpPerception`). Each worker process loads the network
        once and puts a fresh perception LeafSystem around it in every episode (the scene is
        part of the plant, so every seed needs its own diagram). Seeds that its training data
        holds are refused, and every demo scene where that data is not found
        (`seeds.check_training_seeds`).
    demonstrator-tool, demonstrator-camera, demonstrator-neighbours: the demonstrator's
        first proposal (the nominal sweep, drawn from the scene's ground truth, not from the
        image) to the side its rule "tool", "camera" or "neighbours" picks (`preferred_side`),
        one try per scene.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.episodes.runner import EpisodeTask, mean_timing
from rgb2dmp.diagrams.episodes.seeds import check_training_seeds
from rgb2dmp.diagrams.station.scenario import Scenario, ViewpointConfig, load_scenario
from rgb2dmp.diagrams.station.viewpoint import (
    DEFAULT_DISTANCE,
    VIEWPOINTS,
    build_at_viewpoint,
    random_viewpoint,
)
from rgb2dmp.diagrams.unveil.backgrounds import BACKGROUNDS
from rgb2dmp.diagrams.unveil.demonstrator import (
    N_KERNELS,
    FirstSide,
    SweepWeights,
    nominal_sweep,
)
from rgb2dmp.diagrams.unveil.episode import MakeUnveilDiagram, RunUnveil
from rgb2dmp.learned.perception import DmpPerception, load_perception_parts
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import XY_KIND

__all__ = [
    "DEMONSTRATORS",
    "UnveilPolicy",
    "UnveilSpec",
    "UnveilTask",
    "load_unveil_policy",
    "RunUnveilSpec",
    "unveil_scenario",
]

DEMONSTRATORS = {
    "demonstrator-tool": "tool",
    "demonstrator-camera": "camera",
    "demonstrator-neighbours": "neighbours",
}
"""The demonstrator policies and the rule of their first sweep's side (`preferred_side`)."""


@dataclass(frozen=True)
class UnveilSpec:
    """What one unveil episode runs.

    Attributes:
        seed: the scene seed.
        viewpoint: one of VIEWPOINTS.
        background: one of BACKGROUNDS (`VineSceneConfig.background`).
        texture_cache_dir: for "busy": None uses the four committed textures of the success
            table; a folder, the scene seed's own texture generated there (the demos' busy
            backgrounds, never one of the table's).
    """

    seed: int
    viewpoint: str = "default"
    background: str = "white"
    texture_cache_dir: str | None = None

    def validate(self) -> None:
        """Raises InputError naming the first bad field."""
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed must be an integer >= 0; got {self.seed!r}")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0; got {self.seed}")
        if self.viewpoint not in VIEWPOINTS:
            raise InputError(f"viewpoint must be one of {VIEWPOINTS}; got {self.viewpoint!r}")
        if self.background not in BACKGROUNDS:
            raise InputError(f"background must be one of {BACKGROUNDS}; got {self.background!r}")


def unveil_scenario(spec: UnveilSpec, viewpoint: ViewpointConfig | None = None) -> Scenario:
    """The "unveil" Scenario of an episode: its scene seed, background and viewpoint.

    Args:
        spec: the episode.
        viewpoint: where the camera arm holds the camera; None for the default viewpoint, or
            the seed's first random draw when spec.viewpoint is "random".
    """
    spec.validate()
    if viewpoint is None:
        viewpoint = (
            random_viewpoint(spec.seed)
            if spec.viewpoint == "random"
            else ViewpointConfig(distance=DEFAULT_DISTANCE)
        )
    base = load_scenario("unveil")
    scene = replace(
        base.scene_config, background=spec.background, texture_cache_dir=spec.texture_cache_dir
    )
    return replace(base, scene_seed=int(spec.seed), scene_config=scene, viewpoint=viewpoint)


@dataclass(frozen=True)
class UnveilPolicy:
    """A loaded unveil policy (`load_unveil_policy`).

    Attributes:
        name: the ``--policy`` it was loaded from.
        first_side: a demonstrator's first-side rule; None for a checkpoint.
        perception: a checkpoint's `DmpPerception` arguments (`load_perception_parts`); None
            for a demonstrator.
        threads: torch CPU threads of the network's forward pass.
    """

    name: str
    first_side: str | None = None
    perception: dict | None = None
    threads: int = 1


def _check_policy_name(policy: str) -> None:
    if str(policy) not in DEMONSTRATORS and not Path(policy).is_dir():
        raise InputError(
            f"--policy must be a checkpoint folder or one of {sorted(DEMONSTRATORS)}; "
            f"got {str(policy)!r}"
        )


def load_unveil_policy(policy: str | Path, threads: int = 1) -> UnveilPolicy:
    """A checkpoint folder's network (loaded once) or a demonstrator, by its ``--policy``;
    `threads`: torch CPU threads of the network (one per worker process in `rgb2dmp episodes`).

    Raises:
        InputError: neither a folder nor a key of DEMONSTRATORS.
    """
    _check_policy_name(policy)
    name = str(policy)
    if name in DEMONSTRATORS:
        return UnveilPolicy(name, first_side=DEMONSTRATORS[name])
    return UnveilPolicy(name, perception=load_perception_parts(policy), threads=int(threads))


def _BuildUnveil(policy: UnveilPolicy, scenario: Scenario, meshcat=None):
    """(UnveilDiagram, configure) for a scenario; configure sets the demonstrator's W."""
    if policy.first_side is not None:
        system = FixedWeightsPolicy(np.zeros((2, N_KERNELS)))
        system.set_name("demonstrator")
        unveil = MakeUnveilDiagram(scenario, system, meshcat)
        weights, _ = SweepWeights(unveil, nominal_sweep(FirstSide(unveil, policy.first_side)))

        def configure(root):
            system.SetWeights(system.GetMyMutableContextFromRoot(root), weights)

        return unveil, configure
    system = DmpPerception(**policy.perception, threads=policy.threads)
    system.set_name(policy.perception["config"]["architecture"])
    return MakeUnveilDiagram(scenario, system, meshcat), None


def RunUnveilSpec(policy: UnveilPolicy, spec: UnveilSpec, *, meshcat=None, record_html=None):
    """Runs one unveil episode.

    Args:
        policy: from `load_unveil_policy`.
        spec: the episode.
        meshcat: a Meshcat to visualise in (needed for `record_html`).
        record_html: write the Meshcat recording to this HTML file.

    Returns:
        (record, result): the JSON-ready record (seed, success, visible_stem_fraction,
        visible/unoccluded pixels, stem_index, viewpoint, background, the policy's weights, a
        side network's side and its path network's (`sides`, else None), timing in s) and the
        `UnveilResult`.
    """
    spec.validate()
    start = time.perf_counter()

    def build(viewpoint: ViewpointConfig):
        return _BuildUnveil(policy, unveil_scenario(spec, viewpoint), meshcat)

    (unveil, configure), viewpoint = build_at_viewpoint(spec.seed, spec.viewpoint, build)
    build_s = time.perf_counter() - start
    result = RunUnveil(unveil, configure=configure, record_html=record_html)
    timing = result.timing
    timing.build = build_s
    timing.total += build_s
    visibility = result.visibility
    record = {
        "seed": int(spec.seed),
        "success": bool(result.success),
        "visible_stem_fraction": float(result.visible_stem_fraction),
        "visible_pixels": int(visibility.visible_pixels),
        "unoccluded_pixels": int(visibility.unoccluded_pixels),
        "stem_index": int(visibility.stem_index),
        "viewpoint": viewpoint,
        "background": spec.background,
        "weights": np.round(result.weights, 6).tolist(),
        "sides": _Sides(unveil.policy),
        "timing": {
            **{k: round(float(v), 4) for k, v in asdict(timing).items()},
            "real_time_factor": round(float(timing.real_time_factor), 3),
        },
    }
    return record, result


def _Sides(policy) -> dict | None:
    """A side network's choice in the episode (+1: image right) and the path network's own;
    None for other policies."""
    if getattr(policy, "last_side", None) is None:
        return None
    return {"chosen": policy.last_side, "path_network": policy.last_path_network_side}


class UnveilTask(EpisodeTask):
    """The unveil task (see the module docstring)."""

    name = "unveil"
    policies = tuple(DEMONSTRATORS)
    sample_kind = XY_KIND

    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        group.add_argument("--viewpoint", default="default", choices=VIEWPOINTS)
        group.add_argument("--background", default="white", choices=BACKGROUNDS)

    def specs(self, seeds: range, args: argparse.Namespace) -> list[UnveilSpec]:
        specs = [UnveilSpec(int(s), args.viewpoint, args.background) for s in seeds]
        for spec in specs:
            spec.validate()
        return specs

    def settings(self, args: argparse.Namespace) -> dict:
        return {"viewpoint": args.viewpoint, "background": args.background}

    def check_policy(self, policy: str, seeds: range) -> list[str]:
        _check_policy_name(policy)
        if str(policy) in DEMONSTRATORS:
            return []
        self.check_checkpoint_kind(policy)
        notes = check_training_seeds(policy, seeds)
        load_unveil_policy(policy)  # refused here, not in a worker process
        return notes

    def load_policy(self, policy: str) -> UnveilPolicy:
        return load_unveil_policy(policy)

    def run_episode(self, policy: UnveilPolicy, spec: UnveilSpec) -> tuple[dict, np.ndarray]:
        record, result = RunUnveilSpec(policy, spec)
        return record, result.image_after

    def label(self, record: dict) -> str:
        return f"seed {record['seed']}: {record['visible_stem_fraction']:.2f}"

    def describe(self, record: dict) -> str:
        v = record["viewpoint"]
        return (
            f"visible stem fraction {record['visible_stem_fraction']:.3f} (camera "
            f"{v['distance']:.2f} m, yaw {v['yaw_deg']:+.1f}, pitch {v['pitch_deg']:+.1f} deg; "
            f"{record['timing']['total']:.1f} s)"
        )

    def summary_extras(self, records: list[dict]) -> dict:
        fractions = [r["visible_stem_fraction"] for r in records]
        return {
            "visible_stem_fraction": {str(r["seed"]): r["visible_stem_fraction"] for r in records},
            "mean_visible_stem_fraction": float(np.mean(fractions)),
            "mean_timing_s": mean_timing(records),
        }
