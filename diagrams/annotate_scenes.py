"""The logic of ``rgb2dmp annotate``: the scenes a person draws on, their tries and the stored
demonstrations (the web page and its server are `rgb2dmp.diagrams.annotate_server`, the command
`rgb2dmp.diagrams.annotate`).

The paper's procedure: a person draws the unveiling path on the camera image, the path is
projected onto the vine plane (Algorithm 1) and executed, and the image and the path are kept
only if the stem ends unveiled; else the person draws again. Two kinds of scenes:

    UnveilAnnotation: one simulated unveil scene per seed. The scene's station is built once
        (a `FixedWeightsPolicy` named "person", weights set per try) and its camera image at
        t = 0 is shown; a try fits the DMP to the drawn path, runs the episode (`RunUnveil`,
        the Meshcat recording written as a static HTML file) and measures the visible stem
        fraction (`rgb2dmp.diagrams.success`, success at >= 0.8). A success stores the sample
        and moves on; a failure is recorded and the person draws again.
    ImageAnnotation: one scene per PNG file of a folder (e.g. a real camera's 640 x 480
        images), nothing executed: a drawn path is stored at once.

A drawn path: the pointer's points in image pixels (x right, y down, continuous coordinates in
which pixel (u, v) covers [u, u + 1) x [v, v + 1), as `rgb2dmp.system.pinhole` measures
Drake's images), in drawing order; `FitDrawnPath` checks it and resamples it to N_PATH_POINTS
points equally spaced along its length (the DMP's phase then runs at a constant speed along
the drawn curve, whatever the pointer's event rate), the sample's ``trajectory_px_xy``; the DMP
weights (K = N_KERNELS) are fitted to those points, as `write_sample` fits them.

Files under the output folder DIR (``--out``):
    DIR/<split>/<name>/rgb.png + demo.json: a stored sample (`rgb2dmp.learned.dataset`,
        written atomically by `write_sample`), readable by ``rgb2dmp train`` and
        ``rgb2dmp show-dataset``. ``meta.policy`` is "person"; an unveil sample's meta has the
        demonstrator's fields where they apply (`rgb2dmp.diagrams.demonstrator`: scene seed,
        camera, task plane, viewpoint, background, ``tries``, the visible fraction of each try).
    DIR/annotate/<split>/<name>/tries.json: the scene's tries (each try's path and outcome)
        and whether it was skipped, rewritten atomically after each try.
    DIR/annotate/<split>/<name>/try_NN_after.png, try_NN_episode.html: an unveil try's camera
        image at the end (the executed path drawn in red) and its Meshcat recording.

Resuming: a scene whose sample loads, or which was skipped, is not shown again; a scene's
tries.json carries its tries over a restart, so a closed tab or a stopped server loses at most
the path being drawn. A skipped scene comes back when its tries.json is deleted.
"""

from __future__ import annotations

import abc
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.diagrams.generate_demos import SPLITS
from rgb2dmp.learned.dataset import IMAGE_SIZE_HW, is_complete_sample, write_sample
from rgb2dmp.system.atomic_files import write_atomic, write_text_atomic
from rgb2dmp.system.dmp import fit_weights, kernel_matrix
from rgb2dmp.system.errors import InputError

__all__ = [
    "FILES_FOLDER",
    "MAX_PATH_POINTS",
    "MIN_PATH_LENGTH_PX",
    "N_KERNELS",
    "N_PATH_POINTS",
    "PERSON_POLICY",
    "RESERVED_SEEDS",
    "Annotation",
    "CheckPersonSeeds",
    "FitDrawnPath",
    "ImageAnnotation",
    "Scene",
    "UnveilAnnotation",
]

FILES_FOLDER = "annotate"
"""DIR/annotate/ holds the tries' files (see the module docstring); not a split's name."""

N_PATH_POINTS = 100
"""Points of a stored path (the real set's N)."""

N_KERNELS = 10
"""K of the DMP fitted to a drawn path (the paper's, the demonstrator's)."""

MAX_PATH_POINTS = 20000
"""Most pointer points a drawn path may have (a minute of drawing at 300 events per second)."""

MIN_PATH_LENGTH_PX = 10.0
"""Shortest drawn path (pixels along it): a click or a twitch is not a path."""

MIN_CHORD_PX = 1.0
"""Least distance (pixels) between the fitted path's start and end: the tool's orientation is
set by the start -> end direction (`rgb2dmp.diagrams.unveil.MIN_CHORD_PX`, the same value)."""

PERSON_POLICY = "person"
"""``meta.policy`` of a sample drawn by a person."""

RESERVED_SEEDS = {
    "EVAL_RANDOM_VIEW_SEEDS": "the random-viewpoint success table",
    "EVAL_BUSY_SEEDS": "the busy-background success table",
    "EVAL_LARGE_SEEDS": "the 800 larger-sample scenes",
    "VALIDATION_SEEDS": "choosing between models",
    "TEST_SEEDS": "the regression tests and the example",
}
"""The ranges of `rgb2dmp.diagrams.seeds` that a person's demos (training data) stay out of."""


def CheckPersonSeeds(seeds: range) -> None:
    """Raises InputError when `seeds` overlaps a range of RESERVED_SEEDS, naming it."""
    from rgb2dmp.diagrams import seeds as registry

    for name, use in RESERVED_SEEDS.items():
        reserved = getattr(registry, name)
        overlap = range(max(seeds.start, reserved.start), min(seeds.stop, reserved.stop))
        if len(overlap):
            raise InputError(
                f"--seeds {seeds.start}:{seeds.stop} overlaps {name} [{reserved.start}, "
                f"{reserved.stop}) ({use}); a person's demos are training data: use scenes "
                "outside the evaluation, validation and test ranges, e.g. 1000:1143"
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
            off-image point, a path shorter than MIN_PATH_LENGTH_PX, or a fitted path whose
            start and end are under MIN_CHORD_PX apart.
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


@dataclass(frozen=True)
class Scene:
    """One scene to draw on.

    Attributes:
        name: its sample's folder name (``person_SSSSSS`` for scene seed S, the PNG's stem).
        label: how the page names it.
        seed: the scene seed (UnveilAnnotation); None for an image.
        image_file: the PNG (ImageAnnotation); None for a simulated scene.
    """

    name: str
    label: str
    seed: int | None = None
    image_file: Path | None = None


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
    """The page's wording: "unveil" or "images"."""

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
        """What the page shows: the mode, the split, the current scene (None when all are done)
        and the progress."""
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
            }
        return {
            "mode": self.mode,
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
    def Image(self, scene: Scene) -> np.ndarray:
        """The scene's image, RGB uint8, shape (480, 640, 3)."""

    @abc.abstractmethod
    def Submit(self, name: str, points_px) -> dict:
        """A drawn path for the current scene `name`: checked, tried and, when kept, stored.

        Returns:
            The outcome: {"scene", "label", "try", "success", "stored_as" (``<split>/<name>``
            or None), "seconds"} and, for an executed try, "visible_stem_fraction",
            "threshold", "after_url", "recording_url".

        Raises:
            InputError: not the current scene, or a bad path (`FitDrawnPath`).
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

    def _Store(self, scene: Scene, image: np.ndarray, path_px: np.ndarray, meta: dict) -> str:
        """Writes the sample (over an incomplete folder of the same name); returns
        ``<split>/<name>``."""
        write_sample(self.SampleDir(scene), image, path_px, N_KERNELS, meta, overwrite=True)
        self._stored.add(scene.name)
        return f"{self.split}/{scene.name}"


class ImageAnnotation(Annotation):
    """The page on one's own images (see the module docstring): each PNG of a folder.

    Args:
        images: a folder of 640 x 480 PNG files (``*.png``, any case; hidden files ignored),
            shown in name order; a sample is named by its file's stem.
        out, split, task: as for `Annotation`.

    Raises:
        InputError: no such folder, no PNG in it, two files with one stem, or a file that is
            not a readable 640 x 480 image.
    """

    mode = "images"

    def __init__(self, images: Path, out: Path, split: str, task: str = "unveil"):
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
        super().__init__(scenes, out, split, task)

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
    """A scene's diagram, its policy and what the camera sees at t = 0."""

    name: str
    unveil: object
    policy: object
    image: np.ndarray


class UnveilAnnotation(Annotation):
    """The simulated unveil scenes of `seeds` (see the module docstring).

    Builds Drake objects and a Meshcat: construct it, and call it, on one thread.

    Args:
        seeds: scene seeds, none in RESERVED_SEEDS.
        out, split: as for `Annotation`.
        viewpoint: "default" or "random" (each scene's random viewpoint).
        background: one of `generate_demos.DEMO_BACKGROUNDS` ("mixed": by the seed's place
            in `seeds`, as generate-demos does by slot).

    Raises:
        InputError: reserved seeds, a bad viewpoint or background.
    """

    mode = "unveil"

    def __init__(
        self,
        seeds: range,
        out: Path,
        split: str,
        viewpoint: str = "default",
        background: str = "white",
    ):
        CheckPersonSeeds(seeds)
        # torch (through rgb2dmp.learned) before anything renders with VTK (DEVELOPERS.md).
        import rgb2dmp.learned  # noqa: F401
        from rgb2dmp.diagrams.generate_demos import SlotEpisode

        self._specs = {
            int(seed): SlotEpisode(int(seed), viewpoint, background, slot)
            for slot, seed in enumerate(seeds)
        }
        for spec in self._specs.values():
            spec.Validate()
        scenes = [Scene(f"person_{s:06d}", f"scene seed {s}", seed=s) for s in seeds]
        super().__init__(scenes, out, split, "unveil")
        self._built: _BuiltScene | None = None
        self._meshcat = None

    def _Build(self, scene: Scene) -> _BuiltScene:
        """The scene's diagram, built once while it is the current one."""
        if self._built is not None and self._built.name == scene.name:
            return self._built
        from pydrake.geometry import Meshcat, MeshcatParams

        from rgb2dmp.diagrams.camera_policy import Rgb
        from rgb2dmp.diagrams.policies import FixedWeightsPolicy
        from rgb2dmp.diagrams.unveil import MakeUnveilDiagram
        from rgb2dmp.diagrams.unveil_task import UnveilScenario
        from rgb2dmp.diagrams.viewpoints import BuildAtViewpoint

        self._built = None
        if self._meshcat is None:
            self._meshcat = Meshcat(MeshcatParams(host="127.0.0.1"))
        self._meshcat.Delete()
        spec = self._specs[scene.seed]
        policy = FixedWeightsPolicy(np.zeros((2, N_KERNELS)))
        policy.set_name(PERSON_POLICY)
        unveil, _ = BuildAtViewpoint(
            scene.seed,
            spec.viewpoint,
            lambda viewpoint: MakeUnveilDiagram(
                UnveilScenario(spec, viewpoint), policy, self._meshcat
            ),
        )
        image = Rgb(unveil.diagram.GetOutputPort("camera.rgb_image").Eval(unveil.CreateContext()))
        self._built = _BuiltScene(scene.name, unveil, policy, image)
        return self._built

    def Image(self, scene: Scene) -> np.ndarray:
        return self._Build(scene).image

    def Submit(self, name: str, points_px) -> dict:
        from rgb2dmp.diagrams.success import SUCCESS_VISIBLE_FRACTION
        from rgb2dmp.diagrams.unveil import RunUnveil

        start = time.perf_counter()
        scene = self._CheckCurrent(name)
        path_px, weights = FitDrawnPath(points_px)
        built = self._Build(scene)
        log = self._logs[scene.name]
        k = len(log["tries"]) + 1
        folder = self._TriesDir(scene)
        folder.mkdir(parents=True, exist_ok=True)
        html, after = folder / f"try_{k:02d}_episode.html", folder / f"try_{k:02d}_after.png"

        def configure(root):
            built.policy.SetWeights(built.policy.GetMyMutableContextFromRoot(root), weights)

        result = RunUnveil(built.unveil, configure=configure, record_html=html)
        after_bgr = cv2.cvtColor(result.image_after, cv2.COLOR_RGB2BGR)
        points = np.round(result.path_px * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(after_bgr, [points], False, (0, 0, 255), 2, cv2.LINE_AA, 4)
        ok, encoded = cv2.imencode(".png", after_bgr)
        assert ok, "PNG encoding of a uint8 image does not fail"
        write_atomic(after, lambda tmp: tmp.write_bytes(encoded.tobytes()))
        fraction = float(result.visible_stem_fraction)
        log["tries"].append(
            {
                "try": k,
                "success": bool(result.success),
                "visible_stem_fraction": round(fraction, 4),
                "path_px": np.round(path_px, 3).tolist(),
                "after_png": after.name,
                "episode_html": html.name,
                "seconds": round(time.perf_counter() - start, 2),
            }
        )
        self._WriteLog(scene)
        stored_as = None
        if result.success:
            stored_as = self._Store(scene, built.image, path_px, self._Meta(built, result, log))
        relative = f"/files/{self.split}/{scene.name}"
        return {
            "scene": scene.name,
            "label": scene.label,
            "try": k,
            "success": bool(result.success),
            "visible_stem_fraction": fraction,
            "threshold": SUCCESS_VISIBLE_FRACTION,
            "stored_as": stored_as,
            "after_url": f"{relative}/{after.name}",
            "recording_url": f"{relative}/{html.name}",
            "seconds": round(time.perf_counter() - start, 2),
        }

    def _Meta(self, built: _BuiltScene, result, log: dict) -> dict:
        """The sample's meta: the demonstrator's fields that apply to a person's path."""
        unveil = built.unveil
        info = unveil.station.info
        camera, scene = info.camera_info, info.scene
        return {
            "task": "unveil",
            "policy": PERSON_POLICY,
            "scene_seed": int(info.scenario.scene_seed),
            "n_bunches": len(scene.stems),
            "target_index": int(scene.target_index),
            "camera": {
                "fx": camera.focal_x(),
                "fy": camera.focal_y(),
                "cx": camera.center_x(),
                "cy": camera.center_y(),
                "X_WC": np.asarray(result.X_WC).tolist(),
            },
            "task_plane": {
                "p_WP": np.asarray(scene.task_plane_point_W, dtype=float).tolist(),
                "n_W": np.asarray(scene.task_plane_normal_W, dtype=float).tolist(),
            },
            "tool_plane_p_WP": np.asarray(unveil.plane_point_W, dtype=float).tolist(),
            "viewpoint": dataclasses.asdict(info.scenario.viewpoint),
            "background": scene.background,
            "texture": Path(scene.texture_path).name if scene.texture_path else None,
            "tries": len(log["tries"]),
            "visible_stem_fraction": float(result.visible_stem_fraction),
            "visible_stem_fraction_per_try": [t["visible_stem_fraction"] for t in log["tries"]],
        }

    def Close(self) -> None:
        """Drops the scene's diagram and the Meshcat (call it on the thread that made them)."""
        self._built = None
        self._meshcat = None
