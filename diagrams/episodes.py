"""``rgb2dmp episodes``: closed-loop unveil episodes on new scenes and their success rate.

    rgb2dmp episodes --task unveil --policy CKPT_DIR|demonstrator[-camera|-neighbours] --seeds A:B
        [--viewpoint default|random] [--background white|busy|shapes] [--workers N] [--out DIR]
        [--json]

One episode per scene seed in [A, B): the scene is generated from the seed, the camera arm
holds the camera at the viewpoint, the policy sees the camera image once and the tool arm
executes its DMP (`rgb2dmp.diagrams.unveil`); the success is measured from the camera at the end
(`rgb2dmp.diagrams.success`).

Policies:
    CKPT_DIR: a Resnet-DMP or VIMEDNet checkpoint folder (`rgb2dmp.learned.checkpoint`), run by
        the perception system on the camera image. Each worker process loads the network once
        and reuses it for all its episodes (a fresh perception LeafSystem around the same model
        per episode: the scene is part of the plant, so every seed needs its own diagram).
    demonstrator: the demonstrator's first proposal (the nominal sweep to the tool arm's side,
        drawn from the scene's ground truth, not from the image), one try per scene.
    demonstrator-camera: the same with the first side's rule "camera" (away from the camera's
        side when it looks from the tool arm's side, `rgb2dmp.diagrams.demonstrator`).
    demonstrator-neighbours: the same with rule "neighbours" (towards the side on which other
        leaves hinge near the stem; rule "camera" where none or as many hinge on either side).

Seed ranges (scene seeds; disjoint, so no evaluation scene was ever seen in training):
    SIM_DEMO_SEEDS: the sim demos. ``rgb2dmp generate-demos --n N --seed S --max-scenes 3``
        tries the scenes S + slot + j * N, j < 3, i.e. [S, S + 3 N): [1000, 1429) for the 143
        default-view demos (N = 143, S = 1000), [10000, 11200) for the 400 extra default-view
        ones (S = 10000), [20000, 21500) for the 500 random-view ones (S = 20000), [30000,
        31440) and [40000, 41440) for the two sets of 480 random-view ones on mixed
        backgrounds (S = 30000, 40000), [50000, 50720) for 240 more with the tool arm's side
        first (S = 50000, --first-side tool), [60000, 61080) for 360 on each scene's own
        foliage background (S = 60000, --background foliage), [70000, 71200) for 400
        random-view ones on mixed backgrounds with the rule "camera" (S = 70000), [80000,
        80480) for 160 default-view ones likewise (S = 80000).
    EVAL_RANDOM_VIEW_SEEDS (27 scenes), EVAL_BUSY_SEEDS (17 scenes): the success table.
    EVAL_LARGE_SEEDS: 400 more random-view and 400 more busy scenes for the same policies.
    TEST_SEEDS: the regression tests (tests/test_episodes.py).
For a checkpoint whose training data folder is readable, the command refuses seeds that its
samples' ``meta.scene_seed`` (or ``meta.scenes_rejected``) contain.

Viewpoints: "default" is the demos' viewpoint (0.68 m, image plane parallel to the vine);
"random" draws, per episode from the seed (`RandomViewpoint`), the distance uniformly in
[0.5, 1.0] m and the yaw and pitch tilts uniformly in +-MAX_TILT_DEG degrees; a draw the camera
arm cannot reach is redrawn from the same stream.

Output: a tqdm progress bar on stderr, one line per episode and a summary on stdout; with
``--json`` the last stdout line is one JSON object (`Summary`): ``success_rate``, ``n``,
``successes``, ``visible_stem_fraction`` (seed -> fraction), ``episodes`` (the per-seed
records: seed, success, visible_stem_fraction, viewpoint, timing, ...), the settings and the
paths written. ``--out DIR`` writes ``DIR/episodes.json`` (the same object) and
``DIR/contact_sheet.png`` (the final camera frame of each episode framed green for success,
red for failure, labelled with the seed and the fraction).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from rgb2dmp.diagrams.backgrounds import BACKGROUNDS

T = TypeVar("T")

__all__ = [
    "BuildAtViewpoint",
    "EVAL_BUSY_SEEDS",
    "EVAL_LARGE_SEEDS",
    "EVAL_RANDOM_VIEW_SEEDS",
    "MAX_TILT_DEG",
    "SIM_DEMO_SEEDS",
    "TEST_SEEDS",
    "VALIDATION_SEEDS",
    "EpisodeSpec",
    "EpisodeRunner",
    "ContactSheet",
    "EpisodeScenario",
    "ParseSeeds",
    "RandomViewpoint",
    "RunEpisodes",
    "Summary",
    "TrainingSeeds",
    "add_arguments",
    "main",
]

SIM_DEMO_SEEDS = (
    range(1000, 1429),
    range(10000, 11200),
    range(20000, 21500),
    range(30000, 31440),
    range(40000, 41440),
    range(50000, 50720),
    range(60000, 61080),
    range(70000, 71200),
    range(80000, 80480),
)
"""Scene seed ranges the sim demos may use (see the module docstring)."""

EVAL_RANDOM_VIEW_SEEDS = range(5000, 5027)
"""The 27 new scenes of the random-viewpoint success table."""

EVAL_BUSY_SEEDS = range(6000, 6017)
"""The 17 new scenes of the busy-background success table."""

TEST_SEEDS = range(7000, 7100)
"""Scene seeds reserved for the regression tests and the example (examples/unveil.py)."""

VALIDATION_SEEDS = range(8000, 8100)
"""Scene seeds for choosing between models and settings (session 5: 8000-8039 with random
viewpoints, 8040-8059 on the busy background), so that the success table's scenes measure the
choice instead of making it."""

EVAL_LARGE_SEEDS = range(9000, 9800)
"""800 more new scenes, to measure the success table's policies with a smaller spread: 9000-9099
with random viewpoints and 9100-9199 on the busy background (session 7), 9200-9299 and 9300-9399
likewise, then 9400-9599 and 9600-9799 (session 10); never used to choose."""

MAX_TILT_DEG = 10.0
"""Largest yaw and pitch tilt of a random viewpoint (degrees).

Why 10: beyond it, a camera turned towards the tool arm's side (yaw > 0, pitch < 0) sees the
tool arm's links pass in front of the lens while the gripper holds the leaves (measured: seed
5000 at yaw +13, pitch -14 deg ends with the whole image covered by the arm, whatever the
policy), which measures the station's layout, not the policy."""

DEFAULT_DISTANCE = 0.68
"""The demos' camera distance (m)."""

DISTANCE_RANGE = (0.5, 1.0)
"""Random viewpoint distances (m), the camera arm's range."""

VIEWPOINTS = ("default", "random")
TASKS = ("unveil",)
DEMONSTRATORS = {
    "demonstrator-tool": "tool",
    "demonstrator-camera": "camera",
    "demonstrator-neighbours": "neighbours",
}
"""The demonstrator policies and the rule of their first sweep's side (`PreferredSide`)."""

_VIEWPOINT_STREAM = 0x56494557  # "VIEW": the viewpoint's random stream, apart from the scene's.
_MAX_VIEWPOINT_DRAWS = 8
_THUMB_WH = (213, 160)


@dataclass(frozen=True)
class EpisodeSpec:
    """What one episode runs.

    Attributes:
        seed: the scene seed.
        viewpoint: "default" or "random".
        background: "white", "busy" or "shapes" (`VineSceneConfig.background`).
        texture_cache_dir: for "busy": None uses the four committed textures of the success
            table; a folder, the scene seed's own texture generated there (the demos' busy
            backgrounds, never one of the table's).
    """

    seed: int
    viewpoint: str = "default"
    background: str = "white"
    texture_cache_dir: str | None = None

    def Validate(self) -> None:
        """Raises ValueError naming the first bad field."""
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"seed must be an integer >= 0; got {self.seed!r}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0; got {self.seed}")
        if self.viewpoint not in VIEWPOINTS:
            raise ValueError(f"viewpoint must be one of {VIEWPOINTS}; got {self.viewpoint!r}")
        if self.background not in BACKGROUNDS:
            raise ValueError(f"background must be one of {BACKGROUNDS}; got {self.background!r}")


def ParseSeeds(text: str) -> range:
    """The seeds of ``A:B`` (A inclusive, B exclusive, 0 <= A < B), or of a single ``A``.

    Raises:
        ValueError: anything else (the message names --seeds).
    """
    parts = str(text).split(":")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise ValueError(f"--seeds must be A:B with integers 0 <= A < B; got {text!r}") from None
    if len(values) == 1:
        values = [values[0], values[0] + 1]
    if len(values) != 2 or values[0] < 0 or values[1] <= values[0]:
        raise ValueError(f"--seeds must be A:B with integers 0 <= A < B; got {text!r}")
    return range(values[0], values[1])


def ParseSweep(items: list[str]) -> dict:
    """{"field": value} of FIELD=VALUE strings (values: floats).

    Raises:
        ValueError: an item without "=", a value that is not a finite number, a repeated field.
    """
    sweep = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--sweep {item!r}: expected FIELD=VALUE, e.g. radius_ratio=1.5")
        try:
            number = float(value)
        except ValueError:
            number = float("nan")
        if not np.isfinite(number):
            raise ValueError(f"--sweep {item!r}: {value!r} is not a finite number")
        if name in sweep:
            raise ValueError(f"--sweep: {name} given twice")
        sweep[name] = number
    return sweep


def RandomViewpoint(seed: int, draw: int = 0) -> dict:
    """The `draw`-th random viewpoint of scene `seed` (same seed and draw, same viewpoint).

    Returns:
        {"distance": m in [0.5, 1.0], "yaw_deg": ..., "pitch_deg": ...}, tilts in
        [-MAX_TILT_DEG, MAX_TILT_DEG] degrees.
    """
    rng = np.random.default_rng([_VIEWPOINT_STREAM, int(seed)])
    values = rng.uniform(
        [DISTANCE_RANGE[0], -MAX_TILT_DEG, -MAX_TILT_DEG],
        [DISTANCE_RANGE[1], MAX_TILT_DEG, MAX_TILT_DEG],
        size=(int(draw) + 1, 3),
    )[-1]
    return {
        "distance": round(float(values[0]), 4),
        "yaw_deg": round(float(values[1]), 3),
        "pitch_deg": round(float(values[2]), 3),
    }


def EpisodeScenario(spec: EpisodeSpec, viewpoint: dict | None = None):
    """The unveil Scenario of an episode: the scene seed, the background, the viewpoint.

    Args:
        spec: the episode.
        viewpoint: {"distance", "yaw_deg", "pitch_deg"}; None for the default viewpoint (or
            the first random draw when spec.viewpoint is "random").
    """
    from rgb2dmp.diagrams.scenario import LoadScenario

    spec.Validate()
    if viewpoint is None:
        viewpoint = (
            RandomViewpoint(spec.seed)
            if spec.viewpoint == "random"
            else {"distance": DEFAULT_DISTANCE, "yaw_deg": 0.0, "pitch_deg": 0.0}
        )
    scene = f"background: {spec.background}"
    if spec.texture_cache_dir is not None:
        scene += f", texture_cache_dir: {json.dumps(str(spec.texture_cache_dir))}"
    overrides = (
        f"{{scene_seed: {int(spec.seed)}, vine_scene: {{{scene}}}, "
        f"viewpoint: {{distance: {viewpoint['distance']}, yaw_deg: {viewpoint['yaw_deg']}, "
        f"pitch_deg: {viewpoint['pitch_deg']}}}}}"
    )
    return LoadScenario("unveil", overrides=overrides)


def BuildAtViewpoint(spec: EpisodeSpec, build: Callable[[Any], T]) -> tuple[T, dict]:
    """``build(scenario)`` for the episode's scenario, redrawing unreachable random viewpoints.

    With ``spec.viewpoint == "random"``, a draw the camera arm cannot reach (`build` raises
    `station.UnreachableViewpointError`) is replaced by the seed's next draw, up to
    _MAX_VIEWPOINT_DRAWS draws; the default viewpoint is built as it is.

    Args:
        spec: the episode.
        build: builds from an unveil Scenario (a diagram, or a whole demonstration).

    Returns:
        (build's value, the viewpoint used: {"distance", "yaw_deg", "pitch_deg", "draws"}).

    Raises:
        ValueError: from `build`; the last draw's UnreachableViewpointError when none is
            reachable.
    """
    from rgb2dmp.diagrams.station import UnreachableViewpointError

    spec.Validate()
    if spec.viewpoint != "random":
        viewpoint = {"distance": DEFAULT_DISTANCE, "yaw_deg": 0.0, "pitch_deg": 0.0}
        return build(EpisodeScenario(spec, viewpoint)), {**viewpoint, "draws": 1}
    for draw in range(_MAX_VIEWPOINT_DRAWS):
        viewpoint = RandomViewpoint(spec.seed, draw)
        try:
            return build(EpisodeScenario(spec, viewpoint)), {**viewpoint, "draws": draw + 1}
        except UnreachableViewpointError:
            if draw + 1 == _MAX_VIEWPOINT_DRAWS:
                raise


def TrainingSeeds(checkpoint: str | Path) -> tuple[set[int], str | None]:
    """Scene seeds of a checkpoint's training data, when its data folders are readable.

    Reads ``train_config.data`` of the checkpoint's config (one folder or a list; relative
    paths from the current directory, as the training ran), or for a side checkpoint its
    ``data`` and its path checkpoint's, and collects ``meta.scene_seed`` and
    ``meta.scenes_rejected`` of every sample.

    Returns:
        (seeds, the folders read joined by ", "), or (empty set, None) when any folder is
        not there (the seeds cannot all be known).
    """
    from rgb2dmp.learned.checkpoint import load_config
    from rgb2dmp.learned.dataset import dataset_roots
    from rgb2dmp.learned.side_checkpoint import is_side_checkpoint, load_side_config

    if is_side_checkpoint(checkpoint):
        config = load_side_config(checkpoint)
        paths_seeds, paths_data = TrainingSeeds(Path(checkpoint) / config["paths_checkpoint"])
        folders = dataset_roots(config["data"])
        if paths_data is None:
            return set(), None
    else:
        config = load_config(checkpoint)
        data = config.get("train_config", {}).get("data")
        folders = dataset_roots(data) if data else []
        paths_seeds, paths_data = set(), None
    if not folders or not all(f.is_dir() for f in folders):
        return set(), None
    seeds: set[int] = set()
    for demo in (demo for f in folders for demo in f.glob("*/*/demo.json")):
        try:
            meta = json.loads(demo.read_text(encoding="utf-8")).get("meta", {})
        except (json.JSONDecodeError, UnicodeDecodeError, OSError):
            continue
        if isinstance(meta.get("scene_seed"), int):
            seeds.add(meta["scene_seed"])
        seeds.update(s for s in meta.get("scenes_rejected", []) if isinstance(s, int))
    read = ", ".join(str(f) for f in folders)
    return seeds | paths_seeds, read if paths_data is None else f"{read}, {paths_data}"


def _CheckPolicy(policy) -> None:
    if str(policy) not in DEMONSTRATORS and not Path(policy).is_dir():
        raise ValueError(
            f"--policy must be a checkpoint folder or one of {sorted(DEMONSTRATORS)}; "
            f"got {str(policy)!r}"
        )


class EpisodeRunner:
    """Runs unveil episodes with one policy; loads a network checkpoint once.

    Args:
        policy: a checkpoint folder or a key of DEMONSTRATORS.
        threads: torch CPU threads of the perception (a checkpoint policy).
        clear_view: execute the path's mirror when the tool arm would hide the stem
            (`UnveilOptions.clear_view`, `rgb2dmp.diagrams.clear_view`).
        path_scale: (x, y) factors on the policy's path about its start
            (`UnveilOptions.path_scale`).
        sweep: a demonstrator's nominal sweep changed: `SweepParams` fields other than the
            side, e.g. {"radius_ratio": 1.5}; demonstrators only.
    """

    def __init__(
        self,
        policy: str | Path,
        *,
        threads: int | None = 1,
        clear_view: bool = False,
        path_scale: tuple[float, float] = (1.0, 1.0),
        sweep: dict | None = None,
    ):
        from rgb2dmp.diagrams.unveil import UnveilOptions

        self.policy_name = str(policy)
        self.clear_view = bool(clear_view)
        self.path_scale = tuple(float(v) for v in path_scale)
        UnveilOptions(path_scale=self.path_scale).Validate()
        self._model = None
        self._config = None
        self._parts = None
        self._threads = threads
        self._first_side = DEMONSTRATORS.get(self.policy_name)
        self.sweep = CheckSweep(sweep, self._first_side is not None)
        if self._first_side is None:
            from rgb2dmp.learned.perception import load_perception_parts

            _CheckPolicy(policy)
            self._parts = load_perception_parts(policy)
            self._model, self._config = self._parts["model"], self._parts["config"]

    @property
    def is_demonstrator(self) -> bool:
        return self._model is None

    def _Diagram(self, scenario, meshcat=None):
        """(UnveilDiagram, configure) for a scenario; configure sets the demonstrator's W."""
        from rgb2dmp.diagrams.unveil import MakeUnveilDiagram, UnveilOptions

        options = UnveilOptions(clear_view=self.clear_view, path_scale=self.path_scale)
        if self.is_demonstrator:
            from rgb2dmp.diagrams.demonstrator import (
                N_KERNELS,
                FirstSide,
                NominalSweep,
                SweepWeights,
            )
            from rgb2dmp.diagrams.policies import FixedWeightsPolicy

            policy = FixedWeightsPolicy(np.zeros((2, N_KERNELS)))
            policy.set_name("demonstrator")
            unveil = MakeUnveilDiagram(scenario, policy, meshcat, options=options)
            params = NominalSweep(FirstSide(unveil, self._first_side), **self.sweep)
            weights, _ = SweepWeights(unveil, params)

            def configure(root):
                policy.SetWeights(policy.GetMyMutableContextFromRoot(root), weights)

            return unveil, configure
        from rgb2dmp.learned.perception import DmpPerception

        policy = DmpPerception(**self._parts, threads=self._threads)
        policy.set_name(self._config["architecture"])
        return MakeUnveilDiagram(scenario, policy, meshcat, options=options), None

    def Run(self, spec: EpisodeSpec, *, meshcat=None, record_html=None):
        """Runs one episode.

        Args:
            spec: the episode.
            meshcat: a Meshcat to visualise in (needed for `record_html`).
            record_html: write the Meshcat recording to this HTML file.

        Returns:
            (record, result): the JSON-ready record (seed, success, visible_stem_fraction,
            visible/unoccluded pixels, viewpoint, background, the policy's weights, a side
            network's side and its path network's (`sides`, else None), whether ClearViewSide
            ran, mirrored the path and its two coverages, timing) and the `UnveilResult`.
        """
        from rgb2dmp.diagrams.unveil import RunUnveil

        spec.Validate()
        start = time.perf_counter()
        (unveil, configure), viewpoint = BuildAtViewpoint(
            spec, lambda scenario: self._Diagram(scenario, meshcat)
        )
        build = time.perf_counter() - start
        result = RunUnveil(unveil, configure=configure, record_html=record_html)
        timing = result.timing
        timing.build = build
        timing.total += build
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
            "weights": np.round(result.policy_weights, 6).tolist(),
            "clear_view": self.clear_view,
            "path_scale": list(self.path_scale),
            "sweep": dict(self.sweep),
            "sides": _Sides(unveil.policy),
            "mirrored": bool(result.mirrored),
            "clear_view_coverage": None if result.coverage is None else list(result.coverage),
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


def _Thumbnail(rgb: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.resize(rgb, _THUMB_WH, interpolation=cv2.INTER_AREA)


def ContactSheet(records: list[dict], thumbnails: list[np.ndarray], columns: int = 0) -> np.ndarray:
    """A grid of final frames, framed green (success) or red (failure), labelled.

    Args:
        records: the episodes' records (seed, success, visible_stem_fraction).
        thumbnails: RGB uint8 images of one size, shape (h, w, 3), one per record.
        columns: images per row; 0 for about the square root of the count.

    Returns:
        The RGB sheet, uint8.
    """
    import cv2

    if len(records) != len(thumbnails) or not records:
        raise ValueError("records and thumbnails must be non-empty and of the same length")
    h, w = thumbnails[0].shape[:2]
    n = len(records)
    columns = columns or max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / columns)
    border, label_h = 5, 18
    cell_w, cell_h = w + 2 * border, h + 2 * border + label_h
    sheet = np.full((rows * cell_h, columns * cell_w, 3), 255, dtype=np.uint8)
    for k, (record, thumb) in enumerate(zip(records, thumbnails, strict=True)):
        r, c = divmod(k, columns)
        y0, x0 = r * cell_h, c * cell_w
        colour = (0, 170, 0) if record["success"] else (210, 0, 0)
        sheet[y0 : y0 + h + 2 * border, x0 : x0 + cell_w] = colour
        sheet[y0 + border : y0 + border + h, x0 + border : x0 + border + w] = thumb
        text = f"seed {record['seed']}: {record['visible_stem_fraction']:.2f}"
        cv2.putText(
            sheet,
            text,
            (x0 + border, y0 + h + 2 * border + label_h - 5),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            colour,
            1,
            cv2.LINE_AA,
        )
    return sheet


_RUNNER: EpisodeRunner | None = None


def CheckSweep(sweep: dict | None, is_demonstrator: bool) -> dict:
    """A demonstrator's nominal-sweep changes, checked (see EpisodeRunner); {} for None.

    Raises:
        ValueError: changes for a network policy, the side, an unknown field or a bad value.
    """
    from rgb2dmp.diagrams.demonstrator import NominalSweep

    sweep = dict(sweep or {})
    if not sweep:
        return sweep
    if not is_demonstrator:
        raise ValueError(f"sweep changes {sweep} apply to the demonstrators only")
    NominalSweep(1, **sweep)
    return sweep


def _InitWorker(
    policy: str, clear_view: bool, path_scale: tuple[float, float], sweep: dict
) -> None:
    # One thread per worker: the workers are the parallelism.
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)
    global _RUNNER
    _RUNNER = EpisodeRunner(
        policy, threads=1, clear_view=clear_view, path_scale=path_scale, sweep=sweep
    )


def _RunJob(job: tuple[int, str, str]) -> tuple[dict, np.ndarray]:
    seed, viewpoint, background = job
    record, result = _RUNNER.Run(EpisodeSpec(seed, viewpoint, background))
    return record, _Thumbnail(result.image_after)


def RunEpisodes(
    policy: str | Path,
    seeds,
    *,
    viewpoint: str = "default",
    background: str = "white",
    workers: int = 1,
    progress: bool = True,
    on_record=None,
    clear_view: bool = False,
    path_scale: tuple[float, float] = (1.0, 1.0),
    sweep: dict | None = None,
) -> tuple[list[dict], list[np.ndarray]]:
    """Runs one episode per seed, in `workers` spawned processes.

    Args:
        policy: a checkpoint folder or a key of DEMONSTRATORS.
        seeds: the scene seeds (iterable of ints).
        viewpoint: "default" or "random".
        background: one of BACKGROUNDS.
        workers: processes (1: in this process).
        progress: show a tqdm bar on stderr.
        on_record: called with each record as it finishes.
        clear_view, path_scale, sweep: see EpisodeRunner.

    Returns:
        (records, thumbnails) in seed order; thumbnails are the final frames, RGB uint8,
        shape (160, 213, 3).
    """
    from tqdm import tqdm

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds must not be empty")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1; got {workers!r}")
    for seed in seeds:
        EpisodeSpec(seed, viewpoint, background).Validate()
    jobs = [(seed, viewpoint, background) for seed in seeds]
    out: dict[int, tuple[dict, np.ndarray]] = {}
    bar = tqdm(
        total=len(jobs), unit="episode", file=sys.stderr, disable=not progress, dynamic_ncols=True
    )
    pool = None
    try:
        if workers == 1 or len(jobs) == 1:
            global _RUNNER
            _RUNNER = EpisodeRunner(
                policy, threads=1, clear_view=clear_view, path_scale=path_scale, sweep=sweep
            )
            results = map(_RunJob, jobs)
        else:
            pool = multiprocessing.get_context("spawn").Pool(
                min(workers, len(jobs)),
                initializer=_InitWorker,
                initargs=(str(policy), bool(clear_view), tuple(path_scale), dict(sweep or {})),
            )
            results = pool.imap_unordered(_RunJob, jobs)
        for record, thumb in results:
            out[record["seed"]] = (record, thumb)
            successes = sum(r["success"] for r, _ in out.values())
            bar.set_postfix(success=f"{successes}/{len(out)}")
            bar.update(1)
            if on_record is not None:
                on_record(record)
    finally:
        bar.close()
        if pool is not None:
            pool.close()
            pool.join()
    records = [out[s][0] for s in seeds]
    thumbnails = [out[s][1] for s in seeds]
    return records, thumbnails


def Summary(records: list[dict], settings: dict) -> dict:
    """The command's JSON object: settings, success rate, per-seed fractions and records."""
    n = len(records)
    successes = sum(r["success"] for r in records)
    timing_keys = ("build", "capture", "perception", "simulation", "rendering", "total")
    return {
        **settings,
        "n": n,
        "successes": successes,
        "success_rate": successes / n if n else None,
        "visible_stem_fraction": {str(r["seed"]): r["visible_stem_fraction"] for r in records},
        "mean_visible_stem_fraction": float(np.mean([r["visible_stem_fraction"] for r in records])),
        "mean_timing_s": {
            k: round(float(np.mean([r["timing"][k] for r in records])), 4) for k in timing_keys
        },
        "episodes": records,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="unveil", choices=TASKS, help="task (unveil)")
    parser.add_argument(
        "--policy",
        required=True,
        help=f"checkpoint folder or one of {sorted(DEMONSTRATORS)} (ground truth)",
    )
    parser.add_argument("--seeds", required=True, help="scene seeds A:B (B exclusive)")
    parser.add_argument("--viewpoint", default="default", choices=VIEWPOINTS)
    parser.add_argument("--background", default="white", choices=BACKGROUNDS)
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument(
        "--clear-view",
        action="store_true",
        help="execute the path's mirror when the tool arm holding its end would hide the stem",
    )
    parser.add_argument(
        "--path-scale",
        type=float,
        nargs=2,
        default=(1.0, 1.0),
        metavar=("SX", "SY"),
        help="scale the policy's path about its start, per image axis (default 1 1)",
    )
    parser.add_argument(
        "--sweep",
        nargs="+",
        default=[],
        metavar="FIELD=VALUE",
        help="a demonstrator's nominal sweep changed, e.g. radius_ratio=1.5 (SweepParams fields)",
    )
    parser.add_argument("--out", type=Path, default=None, help="folder for the sheet and records")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bar")


def main(args: argparse.Namespace) -> int:
    import cv2

    seeds = ParseSeeds(args.seeds)
    sweep = ParseSweep(args.sweep)
    CheckSweep(sweep, args.policy in DEMONSTRATORS)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1; got {args.workers}")
    _CheckPolicy(args.policy)
    if args.policy not in DEMONSTRATORS:
        trained, data = TrainingSeeds(args.policy)
        overlap = sorted(set(seeds) & trained)
        if overlap:
            raise ValueError(
                f"--seeds {args.seeds} overlaps the training scenes of {args.policy} "
                f"(data {data}): {overlap[:10]}; pick seeds outside them"
            )
        if data is None:
            print(
                f"note: training data of {args.policy} not found; seeds not checked against it",
                flush=True,
            )
    print(
        f"episodes: {args.task}, policy {args.policy}, seeds {seeds.start}:{seeds.stop} "
        f"({len(seeds)}), viewpoint {args.viewpoint}, background {args.background}, "
        f"{args.workers} worker(s){', clear view' if args.clear_view else ''}"
        f"{'' if tuple(args.path_scale) == (1.0, 1.0) else f', path scale {args.path_scale}'}"
        f"{f', sweep {sweep}' if sweep else ''}",
        flush=True,
    )

    def report(record: dict) -> None:
        v = record["viewpoint"]
        print(
            f"seed {record['seed']}: {'success' if record['success'] else 'failure'}, visible "
            f"stem fraction {record['visible_stem_fraction']:.3f} (camera {v['distance']:.2f} m, "
            f"yaw {v['yaw_deg']:+.1f}, pitch {v['pitch_deg']:+.1f} deg; "
            f"{record['timing']['total']:.1f} s{'; mirrored' if record['mirrored'] else ''})",
            flush=True,
        )

    start = time.perf_counter()
    records, thumbnails = RunEpisodes(
        args.policy,
        seeds,
        viewpoint=args.viewpoint,
        background=args.background,
        workers=args.workers,
        progress=not args.no_progress,
        on_record=report,
        clear_view=args.clear_view,
        path_scale=tuple(args.path_scale),
        sweep=sweep,
    )
    wall = time.perf_counter() - start
    settings = {
        "task": args.task,
        "policy": str(args.policy),
        "seeds": [seeds.start, seeds.stop],
        "viewpoint": args.viewpoint,
        "background": args.background,
        "workers": args.workers,
        "clear_view": args.clear_view,
        "path_scale": list(args.path_scale),
        "sweep": sweep,
        "wall_time_s": round(wall, 2),
    }
    summary = Summary(records, settings)
    if args.out is not None:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        sheet_path = out / "contact_sheet.png"
        records_path = out / "episodes.json"
        sheet = ContactSheet(records, thumbnails)
        if not cv2.imwrite(str(sheet_path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR)):
            raise ValueError(f"--out: could not write {sheet_path}")
        summary["contact_sheet"] = str(sheet_path)
        summary["records"] = str(records_path)
        records_path.write_text(json.dumps(summary, indent=1), encoding="utf-8")
        print(f"wrote {sheet_path} and {records_path}", flush=True)
    print(
        f"success rate {summary['success_rate']:.1%} ({summary['successes']}/{summary['n']}); "
        f"mean visible stem fraction {summary['mean_visible_stem_fraction']:.3f}; "
        f"{wall:.1f} s",
        flush=True,
    )
    if args.json:
        print(json.dumps(summary), flush=True)
    return 0
