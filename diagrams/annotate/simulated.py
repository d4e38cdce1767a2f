"""Simulated scenes, one per seed, each try executed in the station and a success stored:
what the tasks' annotations share (each lane's ``annotate.py`` fills in its task).

The scene's station is built once while it is the current scene (a `FixedWeightsPolicy` named
"person", its weights set per try) and its camera image at t = 0 is shown; a try fits the DMP
to the drawn path (`rgb2dmp.diagrams.annotate.path_fit`), runs the episode with the Meshcat
recording written as a static HTML file, and records the try
(`rgb2dmp.diagrams.annotate.tries`); a success stores the sample and moves on, a failure is
recorded and the person draws again.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from rgb2dmp.diagrams.annotate.annotation import PERSON_POLICY, Annotation, Scene
from rgb2dmp.diagrams.annotate.path_fit import N_KERNELS
from rgb2dmp.diagrams.annotate.tries import write_after_png
from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy

__all__ = ["BuiltScene", "Executed", "SimulatedAnnotation"]


@dataclass
class BuiltScene:
    """A scene's diagram (the task's episode diagram, e.g. an UnveilDiagram), its policy and
    what the camera sees at t = 0."""

    name: str
    episode: object
    policy: object
    image: np.ndarray


@dataclass
class Executed:
    """One executed try.

    Attributes:
        success: the task's success.
        measures: JSON-ready figures of the outcome, into tries.json and the page's outcome.
        text: the outcome in words, for the page.
        path_px: the executed path in the image (pixels), shape (N, 2), drawn on the image
            after.
        image_after: the camera image at the end, RGB uint8.
        result: the task's episode result (e.g. RunUnveil's).
    """

    success: bool
    measures: dict
    text: str
    path_px: np.ndarray
    image_after: np.ndarray
    result: object


class SimulatedAnnotation(Annotation):
    """Simulated scenes, one per seed, each try executed in the station and a success stored
    (see the module docstring): what the tasks' annotations share.

    Builds Drake objects and a Meshcat: construct it, and call it, on one thread.

    A task fills in (its constructor checks its seeds with
    `rgb2dmp.diagrams.episodes.seeds.check_person_scenes` first):
        _FitPath(points_px): the drawn path checked and fitted: (path_px, weights).
        _BuildScene(scene, meshcat): the scene's `BuiltScene`, its policy `_PersonPolicy`.
        _Execute(scene, built, configure, record_html): one episode, as an `Executed`.
        _Sample(scene, built, path_px, executed, log): a success's (image, path_px, meta,
            target_mask) for `write_sample`, `log` holding every try.

    Args:
        scenes, out, split, task: as for `Annotation`; each scene has its seed.
    """

    def __init__(self, scenes: list[Scene], out: Path, split: str, task: str):
        super().__init__(scenes, out, split, task)
        self._built: BuiltScene | None = None
        self._meshcat = None

    @staticmethod
    def _PersonPolicy(n_dofs: int):
        """The FixedWeightsPolicy "person" of n_dofs x N_KERNELS weights, set per try."""
        policy = FixedWeightsPolicy(np.zeros((n_dofs, N_KERNELS)))
        policy.set_name(PERSON_POLICY)
        return policy

    @abc.abstractmethod
    def _fit_path(self, points_px) -> tuple[np.ndarray, np.ndarray]:
        """(path_px, weights) of a drawn path; InputError for a bad one."""

    @abc.abstractmethod
    def _BuildScene(self, scene: Scene, meshcat) -> BuiltScene:
        """The scene's diagram visualised in `meshcat`, its policy and its image at t = 0."""

    @abc.abstractmethod
    def _Execute(self, scene: Scene, built: BuiltScene, configure, record_html: Path):
        """One episode of `built` (`configure` sets the weights in its fresh root context),
        the Meshcat recording written to `record_html`; returns an `Executed`."""

    @abc.abstractmethod
    def _Sample(
        self, scene: Scene, built: BuiltScene, path_px: np.ndarray, executed: Executed, log: dict
    ) -> tuple:
        """A success's (image, path_px, meta, target_mask or None)."""

    def _Build(self, scene: Scene) -> BuiltScene:
        """The scene's diagram, built once while it is the current one."""
        if self._built is not None and self._built.name == scene.name:
            return self._built
        self._built = None
        if self._meshcat is None:
            self._meshcat = Meshcat(MeshcatParams(host="127.0.0.1"))
        self._meshcat.Delete()
        self._built = self._BuildScene(scene, self._meshcat)
        return self._built

    def image(self, scene: Scene) -> np.ndarray:
        return self._Build(scene).image

    def submit(self, name: str, points_px) -> dict:
        """See `Annotation.submit`; the outcome also holds the task's measures
        (`Executed.measures`)."""
        start = time.perf_counter()
        scene = self._check_current(name)
        path_px, weights = self._fit_path(points_px)
        built = self._Build(scene)
        log = self._logs[scene.name]
        k = len(log["tries"]) + 1
        folder = self._tries_dir(scene)
        folder.mkdir(parents=True, exist_ok=True)
        html, after = folder / f"try_{k:02d}_episode.html", folder / f"try_{k:02d}_after.png"

        def configure(root):
            built.policy.SetWeights(built.policy.GetMyMutableContextFromRoot(root), weights)

        executed = self._Execute(scene, built, configure, html)
        write_after_png(after, executed.image_after, executed.path_px)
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
        self._write_log(scene)
        stored_as = None
        if executed.success:
            stored_as = self._store(scene, *self._Sample(scene, built, path_px, executed, log))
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

    def close(self) -> None:
        """Drops the scene's diagram and the Meshcat (call it on the thread that made them)."""
        self._built = None
        self._meshcat = None
