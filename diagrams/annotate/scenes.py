"""The logic of ``rgb2dmp annotate``: the scenes a person draws on, their tries and the stored
demonstrations (the web page and its server are `rgb2dmp.diagrams.annotate.server`, the command
`rgb2dmp.diagrams.commands.annotate`).

The paper's procedure: a person draws the path on the camera image, the path is projected onto
the task plane (Algorithm 1) and executed, and the image and the path are kept only if the
task succeeds; else the person draws again. Three kinds of scenes:

    UnveilAnnotation: one simulated unveil scene per seed. A try fits the DMP to the drawn
        path, runs the episode (`RunUnveil`) and measures the visible stem fraction
        (`rgb2dmp.diagrams.unveil.success`, success at >= 0.8).
    GraspAnnotation: one simulated clutter table per seed, its target of kind
        `grasp_task.TargetKind` (the scene holds one object of that kind; the page names it).
        The person draws the approach of the gripper's finger tips (start away from the target,
        end at it: the fingers close on what lies `grasp_policies.PAD_SETBACK` behind the tips
        where the path ends); the gripper's yaw is constant along the path, the direction
        from the drawn start to the drawn end (`FitGraspPath`), as the ground-truth policies'
        straight paths have it. A try is one attempt, executed as `grasp_task.RunGraspSpec`
        executes the ground-truth policies (`RunGrasp` with `generate_demos.GraspDemoOptions`:
        one attempt, a failed try means "draw again"); success is the target grasped and
        lifted (`GraspResult.success`).
    ImageAnnotation: one scene per PNG file of a folder (e.g. a real camera's 640 x 480
        images), nothing executed: a drawn unveil path is stored at once. (A grasp sample
        needs its target's mask, which one's own images lack: grasp scenes are simulated.)

The two simulated kinds share `SimulatedAnnotation`: the scene's station is built once while it
is the current scene (a `FixedWeightsPolicy` named "person", its weights set per try) and its
camera image at t = 0 is shown; a try runs the episode with the Meshcat recording written as a
static HTML file; a success stores the sample and moves on, a failure is recorded and the
person draws again.

A drawn path: the pointer's points in image pixels (x right, y down, continuous coordinates in
which pixel (u, v) covers [u, u + 1) x [v, v + 1), as `rgb2dmp.system.pinhole` measures
Drake's images), in drawing order; `FitDrawnPath` checks it and resamples it to N_PATH_POINTS
points equally spaced along its length (the DMP's phase then runs at a constant speed along
the drawn curve, whatever the pointer's event rate); the DMP weights (K = N_KERNELS) are fitted
to those points, as `write_sample` fits them. An unveil sample's ``trajectory_px_xy`` is that
path; a grasp sample's is the executed DMP path W phi(s) with its yaw, as the grasp demos'
(`generate_demos.GraspSample`).

Files under the output folder DIR (``--out``):
    DIR/<split>/<name>/rgb.png + demo.json (+ target_mask.png for a grasp sample): a stored
        sample (`rgb2dmp.learned.dataset`, written atomically by `write_sample`), readable by
        ``rgb2dmp train`` and ``rgb2dmp show-dataset``. ``meta.policy`` is "person"; the meta
        has the demonstrators' fields where they apply (unveil, `rgb2dmp.diagrams.
        demonstrator`: scene seed, camera, task plane, viewpoint, background, the visible
        fraction of each try; grasp, `generate_demos.GraspSample`: scene seed, target kind,
        outcome, the failure of each try) and ``tries``.
    DIR/annotate/<split>/<name>/tries.json: the scene's tries (each try's path and outcome)
        and whether it was skipped, rewritten atomically after each try.
    DIR/annotate/<split>/<name>/try_NN_after.png, try_NN_episode.html: an executed try's
        camera image at the end (the executed path drawn in red) and its Meshcat recording.

Resuming: a scene whose sample loads, or which was skipped, is not shown again; a scene's
tries.json carries its tries over a restart, so a closed tab or a stopped server loses at most
the path being drawn. A skipped scene comes back when its tries.json is deleted.
"""

from __future__ import annotations

import abc
import json
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.diagrams.commands.generate_demos import SPLITS, GraspDemoOptions, GraspSample
from rgb2dmp.diagrams.episodes import seeds as seed_ranges
from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy, WeightsFromPixelPath
from rgb2dmp.diagrams.grasp.policies import PAD_SETBACK
from rgb2dmp.learned.dataset import IMAGE_SIZE_HW, is_complete_sample, write_sample
from rgb2dmp.system.atomic_files import write_atomic, write_text_atomic
from rgb2dmp.system.dmp import fit_weights, kernel_matrix
from rgb2dmp.system.errors import InputError

__all__ = [
    "FILES_FOLDER",
    "GRASP_RESERVED_SEEDS",
    "MAX_PATH_POINTS",
    "MIN_DRAWN_CHORD_PX",
    "MIN_PATH_LENGTH_PX",
    "N_KERNELS",
    "N_PATH_POINTS",
    "PERSON_POLICY",
    "UNVEIL_RESERVED_SEEDS",
    "Annotation",
    "CheckPersonSeeds",
    "FitDrawnPath",
    "FitGraspPath",
    "GraspAnnotation",
    "GraspOutcomeText",
    "ImageAnnotation",
    "Scene",
    "SimulatedAnnotation",
    "UnveilAnnotation",
    "UnveilOutcomeText",
]

FILES_FOLDER = "annotate"
"""DIR/annotate/ holds the tries' files (see the module docstring); not a split's name."""

N_PATH_POINTS = 100
"""Points of a stored path (the real set's N)."""

N_KERNELS = 10
"""K of the DMP fitted to a drawn path (the paper's, the demonstrators')."""

MAX_PATH_POINTS = 20000
"""Most pointer points a drawn path may have (a minute of drawing at 300 events per second)."""

MIN_PATH_LENGTH_PX = 10.0
"""Shortest drawn path (pixels along it): a click or a twitch is not a path."""

MIN_CHORD_PX = 1.0
"""Least distance (pixels) between the fitted path's start and end: the tool's orientation is
set by the start -> end direction (`rgb2dmp.diagrams.unveil.episode.MIN_CHORD_PX`, the same
value)."""

MIN_DRAWN_CHORD_PX = 10.0
"""Least distance (pixels) between a drawn path's start and end (`FitDrawnPath`): the end is the
DMP's goal and the start -> end direction the tool's orientation (unveil: the fingers' line;
grasp: the gripper's yaw, `FitGraspPath`), which a closed loop lacks."""

PERSON_POLICY = "person"
"""``meta.policy`` of a sample drawn by a person."""

UNVEIL_RESERVED_SEEDS = {
    "EVAL_RANDOM_VIEW_SEEDS": "the random-viewpoint success table",
    "EVAL_BUSY_SEEDS": "the busy-background success table",
    "EVAL_LARGE_SEEDS": "the 800 larger-sample scenes",
    "VALIDATION_SEEDS": "choosing between models",
    "TEST_SEEDS": "the regression tests and the example",
}
"""The ranges of `rgb2dmp.diagrams.episodes.seeds` that a person's unveil demos (training data) stay
out of, with their use."""

GRASP_RESERVED_SEEDS = {
    "GRASP_VALIDATION_SEEDS": "choosing between grasp models",
    "GRASP_TEST_SEEDS": "the grasp regression tests and the example",
    "GRASP_EVAL_SEEDS": "the grasp success table",
    "GRASP_CONFIRM_SEEDS": "the grasp success table's second sample",
    "SEGMENTATION_SEEDS": "the segmentation data",
}
"""The ranges of `rgb2dmp.diagrams.episodes.seeds` that a person's grasp demos stay out of."""


def CheckPersonSeeds(seeds: range, reserved: dict[str, str], advice: str) -> None:
    """Refuses scene seeds of the evaluation, validation and test ranges: a person's demos are
    training data.

    Args:
        seeds: the scene seeds asked for.
        reserved: names of ranges of `rgb2dmp.diagrams.episodes.seeds` (a range, or a dict of ranges
            by split) -> what they are for.
        advice: the seeds to use instead, for the message (e.g. "e.g. 1000:1143").

    Raises:
        InputError: `seeds` overlaps a reserved range; the message names it.
    """
    for name, use in reserved.items():
        value = getattr(seed_ranges, name)
        named = value.items() if isinstance(value, dict) else [(None, value)]
        for split, reserved_range in named:
            overlap = range(
                max(seeds.start, reserved_range.start), min(seeds.stop, reserved_range.stop)
            )
            if len(overlap):
                label = name if split is None else f"{name}[{split!r}]"
                raise InputError(
                    f"--seeds {seeds.start}:{seeds.stop} overlaps {label} "
                    f"[{reserved_range.start}, {reserved_range.stop}) ({use}); a person's demos "
                    f"are training data: use scenes outside the evaluation, validation and test "
                    f"ranges, {advice}"
                )


def FitDrawnPath(points_px) -> tuple[np.ndarray, np.ndarray]:
    """A drawn path checked, resampled along its length and fitted (see the module docstring).

    Args:
        points_px: the pointer's points, pixels, shape (M, 2), in drawing order, on the
            640 x 480 image (x in [0, 640], y in [0, 480]).

    Returns:
        (path_px, weights): the path, shape (N_PATH_POINTS, 2) pixels, its first and last
        points the drawn ones; its DMP weights W, shape (2, N_KERNELS), normalised image
        coordinates (row 0 x / width, row 1 y / height).

    Raises:
        InputError: fewer than 2 or more than MAX_PATH_POINTS points, a non-finite or
            off-image point, a path shorter than MIN_PATH_LENGTH_PX, a drawn start and end
            under MIN_DRAWN_CHORD_PX apart (a closed loop), or a fitted path whose start and
            end are under MIN_CHORD_PX apart.
    """
    h, w = IMAGE_SIZE_HW
    points = np.asarray(points_px, dtype=float)
    if points.size == 0:
        points = points.reshape(0, 2)
    if points.ndim != 2 or points.shape[1] != 2:
        raise InputError(f"path must be a list of [x, y] points; got shape {points.shape}")
    if len(points) < 2:
        raise InputError(f"path has {len(points)} point(s); draw a path of at least 2 points")
    if len(points) > MAX_PATH_POINTS:
        raise InputError(f"path has {len(points)} points; at most {MAX_PATH_POINTS} are taken")
    if not np.all(np.isfinite(points)):
        raise InputError("path has a non-finite coordinate (NaN or infinity)")
    off = np.any((points < 0) | (points > [w, h]), axis=1)
    if off.any():
        i = int(np.argmax(off))
        x, y = points[i]
        raise InputError(
            f"path point {i} ({x:.1f}, {y:.1f}) px is off the {w}x{h} image "
            f"(x in [0, {w}], y in [0, {h}])"
        )
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    moved = np.r_[True, steps > 0]
    along = np.r_[0.0, np.cumsum(steps[steps > 0])]
    if along[-1] < MIN_PATH_LENGTH_PX:
        raise InputError(
            f"path is {along[-1]:.1f} px long; draw a path at least {MIN_PATH_LENGTH_PX:g} px long"
        )
    drawn_chord = float(np.linalg.norm(points[-1] - points[0]))
    if drawn_chord < MIN_DRAWN_CHORD_PX:
        raise InputError(
            f"the path's start and end are {drawn_chord:.1f} px apart: a closed loop gives no "
            "goal or direction (the end is the goal, start -> end the tool's orientation); end "
            f"the path at least {MIN_DRAWN_CHORD_PX:g} px from its start"
        )
    at = np.linspace(0.0, along[-1], N_PATH_POINTS)
    path = np.stack([np.interp(at, along, column) for column in points[moved].T], axis=1)
    scale = np.array([w, h], dtype=float)
    weights = fit_weights((path / scale).T, N_KERNELS)
    ends = (weights @ kernel_matrix([0.0, 1.0], N_KERNELS)).T * scale
    chord = float(np.linalg.norm(ends[1] - ends[0]))
    if chord < MIN_CHORD_PX:
        raise InputError(
            f"the fitted path's start and end are {chord:.2f} px apart (under {MIN_CHORD_PX:g}); "
            "draw a path that ends away from its start"
        )
    return path, weights


def FitGraspPath(points_px) -> tuple[np.ndarray, np.ndarray]:
    """A drawn grasp approach checked, resampled and fitted as a 3-DoF grasp path.

    The x, y of the path are `FitDrawnPath`'s; its third DoF, the gripper's image yaw, is
    constant: the direction from the drawn start to the drawn end (atan2(dy, dx) in pixels,
    from image +x towards +y), as the ground-truth policies' straight paths have it
    (`rgb2dmp.diagrams.grasp.policies`).

    Args:
        points_px: the pointer's points, as for `FitDrawnPath`.

    Returns:
        (path_px, weights): the path, shape (N_PATH_POINTS, 3) (x px, y px, yaw rad); its DMP
        weights W, shape (3, N_KERNELS) (x / width, y / height, yaw / 2 pi;
        `policies.WeightsFromPixelPath`).

    Raises:
        InputError: a path `FitDrawnPath` refuses (among them a drawn start and end under
            MIN_DRAWN_CHORD_PX apart: no direction to approach along).
    """
    h, w = IMAGE_SIZE_HW
    path_xy, _ = FitDrawnPath(points_px)
    dx, dy = path_xy[-1] - path_xy[0]
    yaw = np.full(len(path_xy), np.arctan2(dy, dx))
    path = np.column_stack([path_xy, yaw])
    return path, WeightsFromPixelPath(path, (w, h), N_KERNELS)


@dataclass(frozen=True)
class Scene:
    """One scene to draw on.

    Attributes:
        name: its sample's folder name (``person_SSSSSS`` for scene seed S, the PNG's stem).
        label: how the page names it.
        seed: the scene seed (a simulated scene); None for an image.
        image_file: the PNG (ImageAnnotation); None for a simulated scene.
        target: the grasp target's kind (GraspAnnotation); None otherwise.
    """

    name: str
    label: str
    seed: int | None = None
    image_file: Path | None = None
    target: str | None = None


def _PngBytes(rgb: np.ndarray) -> bytes:
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok, "PNG encoding of a uint8 image does not fail"
    return encoded.tobytes()


class Annotation(abc.ABC):
    """The scenes of one ``rgb2dmp annotate`` run, what is stored of them and their tries.

    Not thread-safe: the server calls it from one thread (`annotate_server.OneThread`).

    Args:
        scenes: the scenes in the order they are shown (distinct names).
        out: the dataset folder DIR (created with DIR/<split>).
        split: one of SPLITS.
        task: ``meta.task`` of the samples.

    Raises:
        InputError: a bad split, `out` a file, or a tries.json that does not read.
    """

    mode = ""
    """The page's wording: "unveil", "grasp" or "images"."""

    kept = None
    """What a stored scene's try achieved, for the page ("unveiled", "grasped"); None where
    nothing is executed."""

    def __init__(self, scenes: list[Scene], out: Path, split: str, task: str):
        if split not in SPLITS:
            raise InputError(f"--split must be one of {list(SPLITS)}; got {split!r}")
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out} is a file; give a dataset folder")
        (out / split).mkdir(parents=True, exist_ok=True)
        self.out, self.split, self.task = out, split, task
        self.files_dir = out / FILES_FOLDER
        self.scenes = list(scenes)
        self._stored = {s.name for s in self.scenes if is_complete_sample(self.SampleDir(s))}
        self._logs = {s.name: self._ReadLog(s) for s in self.scenes}

    def SampleDir(self, scene: Scene) -> Path:
        """DIR/<split>/<name>."""
        return self.out / self.split / scene.name

    def _TriesDir(self, scene: Scene) -> Path:
        return self.files_dir / self.split / scene.name

    def _ReadLog(self, scene: Scene) -> dict:
        path = self._TriesDir(scene) / "tries.json"
        if not path.is_file():
            return {"scene": scene.name, "tries": [], "skipped": False}
        try:
            log = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise InputError(f"{path} is not readable JSON ({error}); fix or delete it") from None
        if (
            not isinstance(log, dict)
            or not isinstance(log.get("tries"), list)
            or not isinstance(log.setdefault("skipped", False), bool)
        ):
            raise InputError(
                f"{path} must hold an object with a list 'tries' and a boolean 'skipped'; fix "
                "or delete it"
            )
        return log

    def _WriteLog(self, scene: Scene) -> None:
        folder = self._TriesDir(scene)
        folder.mkdir(parents=True, exist_ok=True)
        write_text_atomic(folder / "tries.json", json.dumps(self._logs[scene.name], indent=1))

    def Current(self) -> Scene | None:
        """The first scene neither stored nor skipped; None when all are done."""
        for scene in self.scenes:
            if scene.name not in self._stored and not self._logs[scene.name]["skipped"]:
                return scene
        return None

    def Progress(self) -> dict:
        """{"total", "stored", "skipped", "left", "tries"} over all scenes, earlier runs'
        included (tries: executed ones; 0 for images)."""
        stored = len(self._stored)
        skipped = sum(
            1 for s in self.scenes if s.name not in self._stored and self._logs[s.name]["skipped"]
        )
        return {
            "total": len(self.scenes),
            "stored": stored,
            "skipped": skipped,
            "left": len(self.scenes) - stored - skipped,
            "tries": sum(len(log["tries"]) for log in self._logs.values()),
        }

    def State(self) -> dict:
        """What the page shows: the mode, what a kept try achieved, the split, the current
        scene (with its instructions and grasp target; None when all are done) and the
        progress."""
        scene = self.Current()
        current = None
        if scene is not None:
            index = self.scenes.index(scene)
            current = {
                "name": scene.name,
                "label": scene.label,
                "index": index,
                "image_url": f"/api/scenes/{index}/image.png",
                "tries": len(self._logs[scene.name]["tries"]),
                "target": scene.target,
                "help": self.Help(scene),
            }
        return {
            "mode": self.mode,
            "kept": self.kept,
            "task": self.task,
            "split": self.split,
            "out": str(self.out),
            "scene": current,
            "progress": self.Progress(),
        }

    def _CheckCurrent(self, name: str) -> Scene:
        """The current scene if it is named `name`; InputError otherwise."""
        named = [s for s in self.scenes if s.name == name]
        if not named:
            raise InputError(f"scene {name!r} is not one of this run's scenes")
        scene = named[0]
        if scene.name in self._stored or is_complete_sample(self.SampleDir(scene)):
            self._stored.add(scene.name)
            raise InputError(
                f"scene {name!r} is already stored in {self.SampleDir(scene)}; reload the page"
            )
        current = self.Current()
        if scene != current:
            now = "none (all are done)" if current is None else repr(current.name)
            raise InputError(f"scene {name!r} is not the current scene, {now}; reload the page")
        return scene

    def ImagePng(self, index: int) -> bytes:
        """The current scene's image as PNG bytes, if `index` is its index.

        Raises:
            InputError: another index.
        """
        current = self.Current()
        if current is None or not 0 <= index < len(self.scenes) or self.scenes[index] != current:
            raise InputError(f"scene {index} is not the current scene")
        return _PngBytes(self.Image(current))

    @abc.abstractmethod
    def Help(self, scene: Scene) -> str:
        """The page's instructions for drawing on `scene`."""

    @abc.abstractmethod
    def Image(self, scene: Scene) -> np.ndarray:
        """The scene's image, RGB uint8, shape (480, 640, 3)."""

    @abc.abstractmethod
    def Submit(self, name: str, points_px) -> dict:
        """A drawn path for the current scene `name`: checked, tried and, when kept, stored.

        Returns:
            The outcome: {"scene", "label", "try", "success", "stored_as" (``<split>/<name>``
            or None), "seconds"} and, for an executed try, "result" (the outcome in words),
            the task's measures (`SimulatedAnnotation.Submit`), "after_url",
            "recording_url".

        Raises:
            InputError: not the current scene, or a bad path.
        """

    def Skip(self, name: str) -> dict:
        """Marks the current scene `name` skipped (recorded in its tries.json).

        Returns:
            {"scene", "label", "skipped": True}.
        """
        scene = self._CheckCurrent(name)
        self._logs[scene.name]["skipped"] = True
        self._WriteLog(scene)
        return {"scene": scene.name, "label": scene.label, "skipped": True}

    def _Store(
        self,
        scene: Scene,
        image: np.ndarray,
        path_px: np.ndarray,
        meta: dict,
        target_mask: np.ndarray | None = None,
    ) -> str:
        """Writes the sample (over an incomplete folder of the same name); returns
        ``<split>/<name>``."""
        write_sample(
            self.SampleDir(scene),
            image,
            path_px,
            N_KERNELS,
            meta,
            overwrite=True,
            target_mask=target_mask,
        )
        self._stored.add(scene.name)
        return f"{self.split}/{scene.name}"


class ImageAnnotation(Annotation):
    """The page on one's own images (see the module docstring): each PNG of a folder, an
    unveil path stored at once.

    Args:
        images: a folder of 640 x 480 PNG files (``*.png``, any case; hidden files ignored),
            shown in name order; a sample is named by its file's stem.
        out, split: as for `Annotation`.

    Raises:
        InputError: no such folder, no PNG in it, two files with one stem, or a file that is
            not a readable 640 x 480 image.
    """

    mode = "images"

    def __init__(self, images: Path, out: Path, split: str):
        images = Path(images)
        if not images.is_dir():
            raise InputError(f"--images {images} is not a folder")
        files = sorted(
            p
            for p in images.iterdir()
            if p.is_file() and p.suffix.lower() == ".png" and not p.name.startswith(".")
        )
        if not files:
            raise InputError(f"--images {images} holds no PNG file")
        stems = [p.stem for p in files]
        twice = sorted({s for s in stems if stems.count(s) > 1})
        if twice:
            raise InputError(f"--images {images}: several files named {twice[0]!r}.png")
        h, w = IMAGE_SIZE_HW
        for path in files:
            size = _PngSize(path)
            if size != (w, h):
                got = "not a readable PNG" if size is None else f"{size[0]}x{size[1]}"
                raise InputError(f"--images: {path} must be a {w}x{h} PNG; it is {got}")
        scenes = [Scene(p.stem, f"image {p.name}", image_file=p) for p in files]
        super().__init__(scenes, out, split, "unveil")

    def Help(self, scene: Scene) -> str:
        return (
            "Draw the unveiling path (start by the stem, at the top of the bunch). Submit "
            "stores it and shows the next image."
        )

    def Image(self, scene: Scene) -> np.ndarray:
        bgr = cv2.imread(str(scene.image_file), cv2.IMREAD_COLOR)
        if bgr is None or bgr.shape[:2] != IMAGE_SIZE_HW:
            raise InputError(f"{scene.image_file} is no longer a readable 640x480 PNG")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def Submit(self, name: str, points_px) -> dict:
        start = time.perf_counter()
        scene = self._CheckCurrent(name)
        path_px, _ = FitDrawnPath(points_px)
        meta = {
            "task": self.task,
            "policy": PERSON_POLICY,
            "source_image": scene.image_file.name,
            "tries": 1,
        }
        stored_as = self._Store(scene, self.Image(scene), path_px, meta)
        return {
            "scene": scene.name,
            "label": scene.label,
            "try": 1,
            "success": True,
            "stored_as": stored_as,
            "seconds": round(time.perf_counter() - start, 3),
        }


def _PngSize(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG's header; None when it is not a PNG."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


@dataclass
class _BuiltScene:
    """A scene's diagram (the task's: an UnveilDiagram, a GraspDiagram), its policy and what
    the camera sees at t = 0."""

    name: str
    episode: object
    policy: object
    image: np.ndarray


@dataclass
class _Executed:
    """One executed try.

    Attributes:
        success: the task's success.
        measures: JSON-ready figures of the outcome, into tries.json and the page's outcome.
        text: the outcome in words (`UnveilOutcomeText`, `GraspOutcomeText`).
        path_px: the executed path in the image (pixels), shape (N, 2), drawn on the image
            after.
        image_after: the camera image at the end, RGB uint8.
        result: the episode's result (RunUnveil's, RunGrasp's).
    """

    success: bool
    measures: dict
    text: str
    path_px: np.ndarray
    image_after: np.ndarray
    result: object


def _WriteAfterPng(path: Path, image_after: np.ndarray, path_px: np.ndarray) -> None:
    """The camera image at the end with the executed path in red, written atomically."""
    after_bgr = cv2.cvtColor(image_after, cv2.COLOR_RGB2BGR)
    points = np.round(path_px * 16).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(after_bgr, [points], False, (0, 0, 255), 2, cv2.LINE_AA, 4)
    ok, encoded = cv2.imencode(".png", after_bgr)
    assert ok, "PNG encoding of a uint8 image does not fail"
    write_atomic(path, lambda tmp: tmp.write_bytes(encoded.tobytes()))


class SimulatedAnnotation(Annotation):
    """Simulated scenes, one per seed, each try executed in the station and a success stored
    (see the module docstring): what the unveil and grasp annotations share.

    Builds Drake objects and a Meshcat: construct it, and call it, on one thread.

    A task fills in (its constructor checks its seeds with `CheckPersonSeeds` first):
        _FitPath(points_px): the drawn path checked and fitted: (path_px, weights).
        _BuildScene(scene, meshcat): the scene's `_BuiltScene`, its policy `_PersonPolicy`.
        _Execute(scene, built, configure, record_html): one episode, as an `_Executed`.
        _Sample(scene, built, path_px, executed, log): a success's (image, path_px, meta,
            target_mask) for `write_sample`, `log` holding every try.

    Args:
        scenes, out, split, task: as for `Annotation`; each scene has its seed.
    """

    def __init__(self, scenes: list[Scene], out: Path, split: str, task: str):
        # torch (through rgb2dmp.learned) before anything renders with VTK (DEVELOPERS.md).
        import rgb2dmp.learned  # noqa: F401

        super().__init__(scenes, out, split, task)
        self._built: _BuiltScene | None = None
        self._meshcat = None

    @staticmethod
    def _PersonPolicy(n_dofs: int):
        """The FixedWeightsPolicy "person" of n_dofs x N_KERNELS weights, set per try."""
        policy = FixedWeightsPolicy(np.zeros((n_dofs, N_KERNELS)))
        policy.set_name(PERSON_POLICY)
        return policy

    @abc.abstractmethod
    def _FitPath(self, points_px) -> tuple[np.ndarray, np.ndarray]:
        """(path_px, weights) of a drawn path; InputError for a bad one."""

    @abc.abstractmethod
    def _BuildScene(self, scene: Scene, meshcat) -> _BuiltScene:
        """The scene's diagram visualised in `meshcat`, its policy and its image at t = 0."""

    @abc.abstractmethod
    def _Execute(self, scene: Scene, built: _BuiltScene, configure, record_html: Path):
        """One episode of `built` (`configure` sets the weights in its fresh root context),
        the Meshcat recording written to `record_html`; returns an `_Executed`."""

    @abc.abstractmethod
    def _Sample(
        self, scene: Scene, built: _BuiltScene, path_px: np.ndarray, executed: _Executed, log: dict
    ) -> tuple:
        """A success's (image, path_px, meta, target_mask or None)."""

    def _Build(self, scene: Scene) -> _BuiltScene:
        """The scene's diagram, built once while it is the current one."""
        if self._built is not None and self._built.name == scene.name:
            return self._built
        from pydrake.geometry import Meshcat, MeshcatParams

        self._built = None
        if self._meshcat is None:
            self._meshcat = Meshcat(MeshcatParams(host="127.0.0.1"))
        self._meshcat.Delete()
        self._built = self._BuildScene(scene, self._meshcat)
        return self._built

    def Image(self, scene: Scene) -> np.ndarray:
        return self._Build(scene).image

    def Submit(self, name: str, points_px) -> dict:
        """See `Annotation.Submit`; the outcome also holds the task's measures
        (`_Executed.measures`: unveil "visible_stem_fraction"; grasp "success_attempt",
        "failure", "target_height" (m), "width_closed" (m))."""
        start = time.perf_counter()
        scene = self._CheckCurrent(name)
        path_px, weights = self._FitPath(points_px)
        built = self._Build(scene)
        log = self._logs[scene.name]
        k = len(log["tries"]) + 1
        folder = self._TriesDir(scene)
        folder.mkdir(parents=True, exist_ok=True)
        html, after = folder / f"try_{k:02d}_episode.html", folder / f"try_{k:02d}_after.png"

        def configure(root):
            built.policy.SetWeights(built.policy.GetMyMutableContextFromRoot(root), weights)

        executed = self._Execute(scene, built, configure, html)
        _WriteAfterPng(after, executed.image_after, executed.path_px)
        log["tries"].append(
            {
                "try": k,
                "success": executed.success,
                **executed.measures,
                "path_px": np.round(path_px, 3).tolist(),
                "after_png": after.name,
                "episode_html": html.name,
                "seconds": round(time.perf_counter() - start, 2),
            }
        )
        self._WriteLog(scene)
        stored_as = None
        if executed.success:
            stored_as = self._Store(scene, *self._Sample(scene, built, path_px, executed, log))
        relative = f"/files/{self.split}/{scene.name}"
        return {
            "scene": scene.name,
            "label": scene.label,
            "try": k,
            "success": executed.success,
            **executed.measures,
            "result": executed.text,
            "stored_as": stored_as,
            "after_url": f"{relative}/{after.name}",
            "recording_url": f"{relative}/{html.name}",
            "seconds": round(time.perf_counter() - start, 2),
        }

    def Close(self) -> None:
        """Drops the scene's diagram and the Meshcat (call it on the thread that made them)."""
        self._built = None
        self._meshcat = None


def UnveilOutcomeText(success: bool, visible_stem_fraction: float) -> str:
    """An unveil try's outcome in words: unveiled or not, and the fraction against the
    threshold (`rgb2dmp.diagrams.unveil.success`)."""
    from rgb2dmp.diagrams.unveil.success import SUCCESS_VISIBLE_FRACTION

    verdict = "unveiled" if success else "not unveiled"
    return (
        f"{verdict}, visible stem fraction {visible_stem_fraction:.2f} "
        f"(success at \u2265 {SUCCESS_VISIBLE_FRACTION:g})"
    )


class UnveilAnnotation(SimulatedAnnotation):
    """The simulated unveil scenes of `seeds` (see the module docstring).

    Args:
        seeds: scene seeds, none in UNVEIL_RESERVED_SEEDS.
        out, split: as for `Annotation`.
        viewpoint: "default" or "random" (each scene's random viewpoint).
        background: one of `generate_demos.DEMO_BACKGROUNDS` ("mixed": by the seed's place
            in `seeds`, as generate-demos does by slot).

    Raises:
        InputError: reserved seeds, a bad viewpoint or background.
    """

    mode = "unveil"
    kept = "unveiled"

    def __init__(
        self,
        seeds: range,
        out: Path,
        split: str,
        viewpoint: str = "default",
        background: str = "white",
    ):
        from rgb2dmp.diagrams.commands.generate_demos import SlotEpisode

        CheckPersonSeeds(seeds, UNVEIL_RESERVED_SEEDS, "e.g. 1000:1143 (SIM_DEMO_SEEDS)")
        self._specs = {
            int(seed): SlotEpisode(int(seed), viewpoint, background, slot)
            for slot, seed in enumerate(seeds)
        }
        for spec in self._specs.values():
            spec.Validate()
        scenes = [Scene(f"person_{s:06d}", f"scene seed {s}", seed=s) for s in seeds]
        super().__init__(scenes, out, split, "unveil")

    def Help(self, scene: Scene) -> str:
        return (
            "Draw the path the tool's fingers follow to sweep the leaves off the target stem "
            "(start by the stem, at the top of the bunch). Submit executes it in the simulated "
            "station (a few seconds); an unveiled stem stores the scene, else draw again."
        )

    def _FitPath(self, points_px) -> tuple[np.ndarray, np.ndarray]:
        return FitDrawnPath(points_px)

    def _BuildScene(self, scene: Scene, meshcat) -> _BuiltScene:
        from rgb2dmp.diagrams.episodes.policy_wiring import Rgb
        from rgb2dmp.diagrams.station.viewpoints import BuildAtViewpoint
        from rgb2dmp.diagrams.unveil.episode import MakeUnveilDiagram
        from rgb2dmp.diagrams.unveil.task import UnveilScenario

        spec = self._specs[scene.seed]
        policy = self._PersonPolicy(2)
        unveil, _ = BuildAtViewpoint(
            scene.seed,
            spec.viewpoint,
            lambda viewpoint: MakeUnveilDiagram(UnveilScenario(spec, viewpoint), policy, meshcat),
        )
        image = Rgb(unveil.diagram.GetOutputPort("camera.rgb_image").Eval(unveil.CreateContext()))
        return _BuiltScene(scene.name, unveil, policy, image)

    def _Execute(self, scene: Scene, built: _BuiltScene, configure, record_html: Path):
        from rgb2dmp.diagrams.unveil.episode import RunUnveil

        result = RunUnveil(built.episode, configure=configure, record_html=record_html)
        fraction = float(result.visible_stem_fraction)
        return _Executed(
            success=bool(result.success),
            measures={"visible_stem_fraction": round(fraction, 4)},
            text=UnveilOutcomeText(bool(result.success), fraction),
            path_px=result.path_px,
            image_after=result.image_after,
            result=result,
        )

    def _Sample(
        self, scene: Scene, built: _BuiltScene, path_px: np.ndarray, executed: _Executed, log: dict
    ) -> tuple:
        """The drawn path on the image shown, with the demonstrator's fields that apply."""
        from rgb2dmp.diagrams.unveil.demonstrator import UnveilSceneMeta

        unveil, result = built.episode, executed.result
        meta = {
            **UnveilSceneMeta(unveil, result),
            "policy": PERSON_POLICY,
            "tries": len(log["tries"]),
            "visible_stem_fraction": float(result.visible_stem_fraction),
            "visible_stem_fraction_per_try": [t["visible_stem_fraction"] for t in log["tries"]],
        }
        return built.image, path_px, meta, None


def GraspOutcomeText(result, kind: str, success_height: float) -> str:
    """A grasp try's outcome in words: grasped at which attempt, or the failure
    (`GraspResult.failure`), and the target's height.

    Args:
        result: the try's `GraspResult`.
        kind: the target's kind.
        success_height: `GraspOptions.success_height` (m).
    """
    verdict = (
        f"grasped and lifted at attempt {result.success_attempt}"
        if result.success
        else f"not grasped ({result.failure})"
    )
    return (
        f"{verdict}, the {kind}'s lowest point {100 * result.target_height:.1f} cm above the "
        f"table (success: held by both fingers, {100 * success_height:g} cm up)"
    )


class GraspAnnotation(SimulatedAnnotation):
    """The simulated clutter tables of `seeds`, a target of one kind on each (see the module
    docstring).

    Args:
        seeds: scene seeds, none in GRASP_RESERVED_SEEDS.
        out, split: as for `Annotation`.
        target: the targets' kind (one of `TARGET_KINDS`), or None for TARGET_KINDS[seed % 4]
            (`grasp_task.TargetKind`).

    Raises:
        InputError: reserved seeds, an unknown target kind.
    """

    mode = "grasp"
    kept = "grasped"

    def __init__(self, seeds: range, out: Path, split: str, target: str | None = None):
        from rgb2dmp.diagrams.grasp.task import GraspSpec, TargetKind

        demos = seed_ranges.GRASP_DEMO_SEEDS
        advice = f"e.g. {demos.start}:{demos.start + 100} (GRASP_DEMO_SEEDS)"
        CheckPersonSeeds(seeds, GRASP_RESERVED_SEEDS, advice)
        specs = [GraspSpec(int(s), TargetKind(int(s), target)) for s in seeds]
        for spec in specs:
            spec.Validate()
        scenes = [
            Scene(f"person_{s.seed:06d}", f"scene seed {s.seed}", seed=s.seed, target=s.target)
            for s in specs
        ]
        super().__init__(scenes, out, split, "grasp")

    def Help(self, scene: Scene) -> str:
        kind = scene.target
        return (
            f"Grasp the {kind}: draw the path of the gripper's finger tips across the table, "
            f"from free table away from the {kind} to where the tips stop, about "
            f"{100 * PAD_SETBACK:.0f} cm past its centre (the fingers close on what lies just "
            "behind their tips); what stands in the way is pushed. The robot stands below the "
            "image: approach from below. The gripper points from your path's start to its end "
            "all along (the arrow). Submit executes it in the simulated station (several "
            f"seconds); a grasped and lifted {kind} stores the scene, else draw again."
        )

    def _FitPath(self, points_px) -> tuple[np.ndarray, np.ndarray]:
        return FitGraspPath(points_px)

    def _BuildScene(self, scene: Scene, meshcat) -> _BuiltScene:
        from rgb2dmp.diagrams.episodes.policy_wiring import Rgb
        from rgb2dmp.diagrams.grasp.episode import N_DOFS, MakeGraspDiagram
        from rgb2dmp.diagrams.grasp.task import GraspScenario, GraspSpec

        policy = self._PersonPolicy(N_DOFS)
        grasp = MakeGraspDiagram(
            GraspScenario(GraspSpec(scene.seed, scene.target)),
            policy,
            meshcat,
            options=GraspDemoOptions(),
        )
        image = Rgb(grasp.diagram.GetOutputPort("camera.rgb_image").Eval(grasp.CreateContext()))
        return _BuiltScene(scene.name, grasp, policy, image)

    def _Execute(self, scene: Scene, built: _BuiltScene, configure, record_html: Path):
        from rgb2dmp.diagrams.grasp.episode import RunGrasp

        result = RunGrasp(built.episode, configure=configure, record_html=record_html)
        attempt = result.attempts[0]
        return _Executed(
            success=bool(result.success),
            measures={
                "success_attempt": result.success_attempt,
                "failure": result.failure,
                "target_height": round(result.target_height, 4),
                "width_closed": round(attempt.width_closed, 5),
            },
            text=GraspOutcomeText(result, scene.target, built.episode.options.success_height),
            path_px=attempt.path_px[:, :2],
            image_after=result.image_after,
            result=result,
        )

    def _Sample(
        self, scene: Scene, built: _BuiltScene, path_px: np.ndarray, executed: _Executed, log: dict
    ) -> tuple:
        """The grasp demos' sample of the attempt (`generate_demos.GraspSample`: its image,
        the executed path, the target's mask) with the tries."""
        image, path, meta, target_mask = GraspSample(
            executed.result, int(scene.seed), scene.target, PERSON_POLICY
        )
        meta["tries"] = len(log["tries"])
        meta["failure_per_try"] = [t["failure"] for t in log["tries"]]
        return image, path, meta, target_mask
