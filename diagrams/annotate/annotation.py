"""The scenes of one ``rgb2dmp annotate`` run: which one is current, their tries and the
stored demonstrations (the page and its server are `rgb2dmp.diagrams.annotate.server`).

The paper's procedure: a person draws the path on the camera image, the path is projected onto
the task plane (Algorithm 1) and executed, and the image and the path are kept only if the
task succeeds; else the person draws again. An `Annotation` is one run's scenes: a task's
simulated scenes (`rgb2dmp.diagrams.annotate.simulated.SimulatedAnnotation`, made by the
task's `AnnotationTask`) or the PNG files of a folder
(`rgb2dmp.diagrams.annotate.images.ImageAnnotation`).

Files under the output folder DIR (``--out``):
    DIR/<split>/<name>/rgb.png + demo.json (+ target_mask.png for a grasp sample): a stored
        sample (`rgb2dmp.system.samples`, written atomically by `write_sample`), readable by
        ``rgb2dmp train`` and ``rgb2dmp show-dataset``. ``meta.policy`` is "person"; the meta
        has the task's demonstrator's fields where they apply and ``tries``.
    DIR/annotate/<split>/<name>/: the scene's tries (`rgb2dmp.diagrams.annotate.tries`).

Resuming: a scene whose sample loads, or which was skipped, is not shown again; a scene's
tries.json carries its tries over a restart, so a closed tab or a stopped server loses at most
the path being drawn. A skipped scene comes back when its tries.json is deleted.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.diagrams.annotate.path_fit import N_KERNELS
from rgb2dmp.diagrams.annotate.tries import FILES_FOLDER, read_tries, write_tries
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import SPLITS
from rgb2dmp.system.samples import is_complete_sample, write_sample

__all__ = ["PERSON_POLICY", "Annotation", "Scene"]

PERSON_POLICY = "person"
"""``meta.policy`` of a sample drawn by a person."""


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


def _png_bytes(rgb: np.ndarray) -> bytes:
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok, "PNG encoding of a uint8 image does not fail"
    return encoded.tobytes()


class Annotation(abc.ABC):
    """The scenes of one ``rgb2dmp annotate`` run, what is stored of them and their tries.

    Not thread-safe: the server calls it from one thread
    (`rgb2dmp.diagrams.annotate.server.OneThread`).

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
        self._stored = {s.name for s in self.scenes if is_complete_sample(self.sample_dir(s))}
        self._logs = {s.name: read_tries(self._tries_dir(s), s.name) for s in self.scenes}

    def sample_dir(self, scene: Scene) -> Path:
        """DIR/<split>/<name>."""
        return self.out / self.split / scene.name

    def _tries_dir(self, scene: Scene) -> Path:
        return self.files_dir / self.split / scene.name

    def _write_log(self, scene: Scene) -> None:
        write_tries(self._tries_dir(scene), self._logs[scene.name])

    def current(self) -> Scene | None:
        """The first scene neither stored nor skipped; None when all are done."""
        for scene in self.scenes:
            if scene.name not in self._stored and not self._logs[scene.name]["skipped"]:
                return scene
        return None

    def progress(self) -> dict:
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

    def state(self) -> dict:
        """What the page shows: the mode, what a kept try achieved, the split, the current
        scene (with its instructions and grasp target; None when all are done) and the
        progress."""
        scene = self.current()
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
                "help": self.help(scene),
            }
        return {
            "mode": self.mode,
            "kept": self.kept,
            "task": self.task,
            "split": self.split,
            "out": str(self.out),
            "scene": current,
            "progress": self.progress(),
        }

    def _check_current(self, name: str) -> Scene:
        """The current scene if it is named `name`; InputError otherwise."""
        named = [s for s in self.scenes if s.name == name]
        if not named:
            raise InputError(f"scene {name!r} is not one of this run's scenes")
        scene = named[0]
        if scene.name in self._stored or is_complete_sample(self.sample_dir(scene)):
            self._stored.add(scene.name)
            raise InputError(
                f"scene {name!r} is already stored in {self.sample_dir(scene)}; reload the page"
            )
        current = self.current()
        if scene != current:
            now = "none (all are done)" if current is None else repr(current.name)
            raise InputError(f"scene {name!r} is not the current scene, {now}; reload the page")
        return scene

    def image_png(self, index: int) -> bytes:
        """The current scene's image as PNG bytes, if `index` is its index.

        Raises:
            InputError: another index.
        """
        current = self.current()
        if current is None or not 0 <= index < len(self.scenes) or self.scenes[index] != current:
            raise InputError(f"scene {index} is not the current scene")
        return _png_bytes(self.image(current))

    @abc.abstractmethod
    def help(self, scene: Scene) -> str:
        """The page's instructions for drawing on `scene`."""

    @abc.abstractmethod
    def image(self, scene: Scene) -> np.ndarray:
        """The scene's image, RGB uint8, shape (480, 640, 3)."""

    @abc.abstractmethod
    def submit(self, name: str, points_px) -> dict:
        """A drawn path for the current scene `name`: checked, tried and, when kept, stored.

        Returns:
            The outcome: {"scene", "label", "try", "success", "stored_as" (``<split>/<name>``
            or None), "seconds"} and, for an executed try, "result" (the outcome in words),
            the task's measures (`SimulatedAnnotation.submit`), "after_url",
            "recording_url".

        Raises:
            InputError: not the current scene, or a bad path.
        """

    def skip(self, name: str) -> dict:
        """Marks the current scene `name` skipped (recorded in its tries.json).

        Returns:
            {"scene", "label", "skipped": True}.
        """
        scene = self._check_current(name)
        self._logs[scene.name]["skipped"] = True
        self._write_log(scene)
        return {"scene": scene.name, "label": scene.label, "skipped": True}

    def _store(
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
            self.sample_dir(scene),
            image,
            path_px,
            N_KERNELS,
            meta,
            overwrite=True,
            target_mask=target_mask,
        )
        self._stored.add(scene.name)
        return f"{self.split}/{scene.name}"
