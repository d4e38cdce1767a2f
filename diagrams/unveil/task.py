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
    path:FILE.json: a fixed pixel path (`rgb2dmp.diagrams.episodes.path_policy`), the same on
        every scene, blind to the image; e.g. ``examples/paths/real_mean_path.json``, the mean
        of the real set's train paths (`benchmarks/mean_path.py`).

Scenes (``--vine``, ``--background``, ``--background-images``; `add_scene_arguments` adds the
first and the last to generate-demos and annotate too): the vine generator (`scene.VINES`), and
the backboard: drawn by the project (``--background``), or one of the user's photographs of a
folder picked by the scene seed (``--background-images DIR``, background "photo",
`rgb2dmp.diagrams.unveil.backgrounds.pick_photo`). Each record names its vine and photograph.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.episodes.path_policy import is_path_policy, read_path_policy
from rgb2dmp.diagrams.episodes.runner import EpisodeTask, mean_timing
from rgb2dmp.diagrams.episodes.seeds import check_training_seeds
from rgb2dmp.diagrams.station.scenario import Scenario, ViewpointConfig, load_scenario
from rgb2dmp.diagrams.station.viewpoint import (
    DEFAULT_DISTANCE,
    VIEWPOINTS,
    build_at_viewpoint,
    random_viewpoint,
)
from rgb2dmp.diagrams.unveil.backgrounds import (
    MIN_PHOTO_SIDE_PX,
    PHOTO_BACKGROUND,
    PROCEDURAL_BACKGROUNDS,
    photo_files,
    pick_photo,
)
from rgb2dmp.diagrams.unveil.demonstrator import (
    N_KERNELS,
    FirstSide,
    SweepWeights,
    nominal_sweep,
)
from rgb2dmp.diagrams.unveil.episode import MIN_CHORD_PX, MakeUnveilDiagram, RunUnveil
from rgb2dmp.diagrams.unveil.vine_config import VINES, VineSceneConfig
from rgb2dmp.learned.perception import DmpPerception, load_perception_parts
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW, XY_KIND

__all__ = [
    "DEMONSTRATORS",
    "UnveilPolicy",
    "UnveilSpec",
    "UnveilTask",
    "add_scene_arguments",
    "checked_background_images",
    "load_unveil_policy",
    "RunUnveilSpec",
    "scene_record",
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
        background: one of `backgrounds.BACKGROUNDS` (`VineSceneConfig.background`).
        texture_cache_dir: for "busy": None uses the four committed textures of the success
            table; a folder, the scene seed's own texture generated there (the demos' busy
            backgrounds, never one of the table's).
        vine: the vine generator, one of VINES (`VineSceneConfig.vine`).
        background_images: for background "photo" (and only for it): the folder of
            photographs (`VineSceneConfig.background_images`).
    """

    seed: int
    viewpoint: str = "default"
    background: str = "white"
    texture_cache_dir: str | None = None
    vine: str = "sparse"
    background_images: str | None = None

    def validate(self) -> None:
        """Raises InputError naming the first bad field."""
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed must be an integer >= 0; got {self.seed!r}")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0; got {self.seed}")
        if self.viewpoint not in VIEWPOINTS:
            raise InputError(f"viewpoint must be one of {VIEWPOINTS}; got {self.viewpoint!r}")
        scene = VineSceneConfig(
            background=self.background, vine=self.vine, background_images=self.background_images
        )
        try:
            scene.validate()  # background, vine and background_images
        except ValueError as error:
            raise InputError(str(error)) from None


def add_scene_arguments(group: argparse._ArgumentGroup) -> None:
    """Adds ``--vine`` and ``--background-images`` (the scenes' vine and photographs)."""
    group.add_argument(
        "--vine", default="sparse", choices=VINES, help="the vine generator (default sparse)"
    )
    group.add_argument(
        "--background-images",
        default=None,
        metavar="DIR",
        help="a folder of PNG or JPEG photographs: one of them, picked by the scene seed, "
        "behind each vine instead of the --background board",
    )


def checked_background_images(args: argparse.Namespace) -> str | None:
    """The absolute folder of ``--background-images`` (None without it), once it holds a
    usable photograph and ``--background`` is left at its default; the files it skips are
    named in one warning line on stderr.

    Raises:
        InputError: both options given; a folder `backgrounds.photo_files` refuses.
    """
    folder = args.background_images
    if folder is None:
        return None
    if args.background != "white":
        raise InputError(
            f"--background-images puts photographs where --background {args.background} would "
            "put its board; give one of the two"
        )
    _, skipped = photo_files(folder, "--background-images")
    if skipped:
        print(
            f"warning: --background-images {folder}: skipped {len(skipped)} file(s), not a PNG "
            f"or JPEG that OpenCV reads with {MIN_PHOTO_SIDE_PX} px a side or more: "
            + ", ".join(skipped),
            file=sys.stderr,
            flush=True,
        )
    return str(Path(folder).resolve())


def scene_record(spec: UnveilSpec) -> dict:
    """What a record or a sample's meta names of the scene's world beyond the viewpoint and
    the background: the vine and, for "photo", the photograph's file name."""
    photo = None
    if spec.background_images is not None:
        photo = pick_photo(spec.background_images, spec.seed).name
    return {"vine": spec.vine, "background_image": photo}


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
        base.scene_config,
        background=spec.background,
        texture_cache_dir=spec.texture_cache_dir,
        vine=spec.vine,
        background_images=spec.background_images,
    )
    return replace(base, scene_seed=int(spec.seed), scene_config=scene, viewpoint=viewpoint)


@dataclass(frozen=True)
class UnveilPolicy:
    """A loaded unveil policy (`load_unveil_policy`).

    Attributes:
        name: the ``--policy`` it was loaded from.
        first_side: a demonstrator's first-side rule; None for the others.
        perception: a checkpoint's `DmpPerception` arguments (`load_perception_parts`); None
            for the others.
        threads: torch CPU threads of the network's forward pass.
        weights: a path file's DMP weights W, shape (2, N_KERNELS) (`read_path_policy`); None
            for the others.
    """

    name: str
    first_side: str | None = None
    perception: dict | None = None
    threads: int = 1
    weights: np.ndarray | None = None


def _check_policy_name(policy: str) -> None:
    if (
        str(policy) not in DEMONSTRATORS
        and not is_path_policy(policy)
        and not Path(policy).is_dir()
    ):
        raise InputError(
            f"--policy must be a checkpoint folder or one of {sorted(DEMONSTRATORS)}, or "
            f"path:FILE.json (a path file); got {str(policy)!r}"
        )


def _path_policy(policy: str) -> tuple[UnveilPolicy, str]:
    """A path file's policy and a note on it (`read_path_policy`, K = N_KERNELS).

    Raises:
        InputError: a file `read_path_policy` refuses; a fitted path whose start and end lie
            under MIN_CHORD_PX apart (the episode has no tool direction).
    """
    path = read_path_policy(policy, N_KERNELS)
    ends_px = decode(path.weights, [0.0, 1.0]).T * IMAGE_SIZE_HW[::-1]
    chord = float(np.linalg.norm(ends_px[1] - ends_px[0]))
    if chord < MIN_CHORD_PX:
        raise InputError(
            f"--policy {policy}: the fitted path's start and end are {chord:.2f} px apart "
            f"(under {MIN_CHORD_PX:g}); the tool's direction is the start -> end one: end the "
            "path away from its start"
        )
    note = (
        f"{policy}: one fixed path of {len(path.path_px)} points on every scene, blind to the "
        f"image; its DMP ({N_KERNELS} kernels) lies within {path.fit_error_px:.2f} px of it"
    )
    return UnveilPolicy(path.name, weights=path.weights), note


def load_unveil_policy(policy: str | Path, threads: int = 1) -> UnveilPolicy:
    """A checkpoint folder's network (loaded once) or a demonstrator, by its ``--policy``;
    `threads`: torch CPU threads of the network (one per worker process in `rgb2dmp episodes`).

    Raises:
        InputError: neither a folder nor a key of DEMONSTRATORS nor a path file it can read.
    """
    _check_policy_name(policy)
    name = str(policy)
    if name in DEMONSTRATORS:
        return UnveilPolicy(name, first_side=DEMONSTRATORS[name])
    if is_path_policy(name):
        return _path_policy(name)[0]
    return UnveilPolicy(name, perception=load_perception_parts(policy), threads=int(threads))


def _BuildUnveil(policy: UnveilPolicy, scenario: Scenario, meshcat=None):
    """(UnveilDiagram, configure) for a scenario; configure sets the demonstrator's W."""
    if policy.first_side is not None:
        system = FixedWeightsPolicy(np.zeros((2, N_KERNELS)))
        system.set_name("demonstrator")
        unveil = MakeUnveilDiagram(scenario, system, meshcat)
        side = FirstSide(unveil, policy.first_side)
        weights, _ = SweepWeights(unveil, nominal_sweep(side, scenario.scene_config.vine))

        def configure(root):
            system.SetWeights(system.GetMyMutableContextFromRoot(root), weights)

        return unveil, configure
    if policy.weights is not None:
        system = FixedWeightsPolicy(policy.weights)
        system.set_name("path")
        return MakeUnveilDiagram(scenario, system, meshcat), None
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
        visible/unoccluded pixels, stem_index, viewpoint, background, `scene_record`'s vine
        and photograph, the policy's weights, a side network's side and its path network's
        (`sides`, else None), timing in s) and the `UnveilResult`.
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
        **scene_record(spec),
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
        group.add_argument("--background", default="white", choices=PROCEDURAL_BACKGROUNDS)
        add_scene_arguments(group)

    def specs(self, seeds: range, args: argparse.Namespace) -> list[UnveilSpec]:
        folder = checked_background_images(args)
        background = args.background if folder is None else PHOTO_BACKGROUND
        specs = [
            UnveilSpec(int(s), args.viewpoint, background, vine=args.vine, background_images=folder)
            for s in seeds
        ]
        for spec in specs:
            spec.validate()
        return specs

    def settings(self, args: argparse.Namespace) -> dict:
        folder = args.background_images
        return {
            "viewpoint": args.viewpoint,
            "background": args.background if folder is None else PHOTO_BACKGROUND,
            "vine": args.vine,
            "background_images": None if folder is None else str(Path(folder).resolve()),
        }

    def check_policy(self, policy: str, seeds: range) -> list[str]:
        _check_policy_name(policy)
        if str(policy) in DEMONSTRATORS:
            return []
        if is_path_policy(policy):
            return [_path_policy(str(policy))[1]]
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
