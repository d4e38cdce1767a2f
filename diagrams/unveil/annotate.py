"""The unveil task's part of ``rgb2dmp annotate``: a person's sweeps on simulated vine scenes.

`UnveilAnnotation`: one simulated unveil scene per seed (`slot_episode`, as generate-demos
collects a slot's scene). A try fits the DMP to the drawn path (`fit_drawn_path`), runs the
episode (`RunUnveil`) and measures the visible stem fraction (`rgb2dmp.diagrams.unveil.success`,
success at >= 0.8). The stored sample's ``trajectory_px_xy`` is the drawn path, its meta the
demonstrator's scene fields (`UnveilSceneMeta`: scene seed, camera, task plane, viewpoint,
background, the vine and the photograph of ``--background-images``: `task.scene_record`) with the
visible fraction of each try.

``--images`` (one's own images, nothing executed) stores unveil paths too
(`rgb2dmp.diagrams.annotate.images.ImageAnnotation`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.annotate.annotation import PERSON_POLICY, Annotation, Scene
from rgb2dmp.diagrams.annotate.annotation_task import AnnotationTask
from rgb2dmp.diagrams.annotate.images import ImageAnnotation
from rgb2dmp.diagrams.annotate.path_fit import fit_drawn_path
from rgb2dmp.diagrams.annotate.simulated import BuiltScene, Executed, SimulatedAnnotation
from rgb2dmp.diagrams.episodes.policy_wiring import rgb_array
from rgb2dmp.diagrams.episodes.seeds import UNVEIL_PERSON_REFUSED, check_person_scenes
from rgb2dmp.diagrams.station.viewpoint import build_at_viewpoint
from rgb2dmp.diagrams.unveil.demonstrator import UnveilSceneMeta
from rgb2dmp.diagrams.unveil.demos import DEMO_BACKGROUNDS, slot_episode
from rgb2dmp.diagrams.unveil.episode import MakeUnveilDiagram, RunUnveil
from rgb2dmp.diagrams.unveil.success import SUCCESS_VISIBLE_FRACTION
from rgb2dmp.diagrams.unveil.task import (
    add_scene_arguments,
    checked_background_images,
    scene_record,
    unveil_scenario,
)
from rgb2dmp.system.errors import InputError

__all__ = ["UNVEIL_ANNOTATION", "UnveilAnnotation", "UnveilAnnotationTask", "unveil_outcome_text"]


def unveil_outcome_text(success: bool, visible_stem_fraction: float) -> str:
    """An unveil try's outcome in words: unveiled or not, and the fraction against the
    threshold (`rgb2dmp.diagrams.unveil.success`)."""
    verdict = "unveiled" if success else "not unveiled"
    return (
        f"{verdict}, visible stem fraction {visible_stem_fraction:.2f} "
        f"(success at \u2265 {SUCCESS_VISIBLE_FRACTION:g})"
    )


class UnveilAnnotation(SimulatedAnnotation):
    """The simulated unveil scenes of `seeds` (see the module docstring).

    Args:
        seeds: scene seeds, none in `seeds.UNVEIL_PERSON_REFUSED`.
        out, split: as for `Annotation`.
        viewpoint: "default" or "random" (each scene's random viewpoint).
        background: one of `DEMO_BACKGROUNDS` ("mixed": by the seed's place in `seeds`, as
            generate-demos does by slot).
        vine: the vine generator (`scene.VINES`).
        background_images: a folder of photographs behind the vines instead (`slot_episode`).

    Raises:
        InputError: refused seeds, a bad viewpoint or background.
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
        vine: str = "sparse",
        background_images: str | None = None,
    ):
        check_person_scenes(seeds, UNVEIL_PERSON_REFUSED, "1000:1143 (SIM_DEMO_SEEDS)")
        self._specs = {
            int(seed): slot_episode(int(seed), viewpoint, background, slot, vine, background_images)
            for slot, seed in enumerate(seeds)
        }
        for spec in self._specs.values():
            spec.validate()
        scenes = [Scene(f"person_{s:06d}", f"scene seed {s}", seed=s) for s in seeds]
        super().__init__(scenes, out, split, "unveil")

    def help(self, scene: Scene) -> str:
        return (
            "Draw the path the tool's fingers follow to sweep the leaves off the target stem "
            "(start by the stem, at the top of the bunch). Submit executes it in the simulated "
            "station (a few seconds); an unveiled stem stores the scene, else draw again."
        )

    def _fit_path(self, points_px) -> tuple[np.ndarray, np.ndarray]:
        return fit_drawn_path(points_px)

    def _BuildScene(self, scene: Scene, meshcat) -> BuiltScene:
        spec = self._specs[scene.seed]
        policy = self._PersonPolicy(2)
        unveil, _ = build_at_viewpoint(
            scene.seed,
            spec.viewpoint,
            lambda viewpoint: MakeUnveilDiagram(unveil_scenario(spec, viewpoint), policy, meshcat),
        )
        image = rgb_array(
            unveil.diagram.GetOutputPort("camera.rgb_image").Eval(unveil.CreateContext())
        )
        return BuiltScene(scene.name, unveil, policy, image)

    def _Execute(self, scene: Scene, built: BuiltScene, configure, record_html: Path):
        result = RunUnveil(built.episode, configure=configure, record_html=record_html)
        fraction = float(result.visible_stem_fraction)
        return Executed(
            success=bool(result.success),
            measures={"visible_stem_fraction": round(fraction, 4)},
            text=unveil_outcome_text(bool(result.success), fraction),
            path_px=result.path_px,
            image_after=result.image_after,
            result=result,
        )

    def _Sample(
        self, scene: Scene, built: BuiltScene, path_px: np.ndarray, executed: Executed, log: dict
    ) -> tuple:
        """The drawn path on the image shown, with the demonstrator's fields that apply."""
        unveil, result = built.episode, executed.result
        meta = {
            **UnveilSceneMeta(unveil, result),
            **scene_record(self._specs[scene.seed]),
            "policy": PERSON_POLICY,
            "tries": len(log["tries"]),
            "visible_stem_fraction": float(result.visible_stem_fraction),
            "visible_stem_fraction_per_try": [t["visible_stem_fraction"] for t in log["tries"]],
        }
        return built.image, path_px, meta, None


class UnveilAnnotationTask(AnnotationTask):
    """``rgb2dmp annotate --task unveil``: `UnveilAnnotation` on ``--seeds``, or
    `ImageAnnotation` on ``--images``."""

    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        group.add_argument(
            "--viewpoint",
            default="default",
            choices=("default", "random"),
            help="--seeds: the camera's viewpoint, the default one or each scene's random one",
        )
        group.add_argument(
            "--background",
            default="white",
            choices=DEMO_BACKGROUNDS,
            help="--seeds: the backboard, as for generate-demos",
        )
        add_scene_arguments(group)

    def check_arguments(self, args: argparse.Namespace) -> None:
        if args.images is None:
            return
        for name, default in (
            ("viewpoint", "default"),
            ("background", "white"),
            ("vine", "sparse"),
            ("background_images", None),
        ):
            if getattr(args, name) != default:
                option = "--" + name.replace("_", "-")
                raise InputError(f"{option} is for simulated scenes (--seeds), not --images")

    def make_annotation(
        self, args: argparse.Namespace, seeds: range | None, out: Path, split: str
    ) -> Annotation:
        if seeds is None:
            return ImageAnnotation(args.images, out, split)
        return UnveilAnnotation(
            seeds,
            out,
            split,
            args.viewpoint,
            args.background,
            args.vine,
            checked_background_images(args),
        )


UNVEIL_ANNOTATION = UnveilAnnotationTask()
"""The unveil task's `AnnotationTask` (its `Task.annotation`)."""
