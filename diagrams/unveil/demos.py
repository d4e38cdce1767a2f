"""The unveil task's demos for ``rgb2dmp generate-demos``: the demonstrator on vine scenes.

A slot's scene is collected from the default viewpoint as in the paper or, with ``--viewpoint
random``, from the scene's random viewpoint (`rgb2dmp.diagrams.station.viewpoint.
random_viewpoint`: the same distribution as the evaluation's random viewpoints, drawn from the
scene seed, so disjoint scene seeds give disjoint scenes and viewpoints). The demonstrator
(`rgb2dmp.diagrams.unveil.demonstrator.CollectDemonstration`) proposes up to ``--max-tries``
sweeps, its variations seeded by the slot's variation seed, the first one to the side of
``--first-side`` (`preferred_side`): "tool" (the tool arm's side, the default, as for the
shipped sim checkpoints' demos), "camera" or "neighbours".

Backgrounds (``--background``): "white" as in the paper (busy backgrounds stay unseen);
"foliage", the busy texture of each scene's own seed (`rgb2dmp.diagrams.unveil.backgrounds`,
generated into the texture cache), never one of the four committed textures of the busy-background
success table (those are seeds 0-3; demo scene seeds are >= 1000, and a seed below 4 is
refused); "shapes", the distractor texture of the scene's seed; "mixed" cycles white, foliage,
shapes over the slots (slot i gets ``MIXED_BACKGROUNDS[i % 3]``). The demos stay on these
procedural boards unless ``--background-images DIR`` asks for the user's photographs instead
(background "photo", one picked by the scene seed; `rgb2dmp.diagrams.unveil.task.
add_scene_arguments`), recorded in the settings and in each sample's meta (``background``,
``background_image``, ``texture``). ``--vine`` picks the vine generator, likewise recorded.

Every scene seed lies in one range of `seeds.SIM_DEMO_SEEDS`.
"""

from __future__ import annotations

import argparse

from rgb2dmp.diagrams.episodes.demos import DemoTask, SceneDemo
from rgb2dmp.diagrams.episodes.seeds import check_demo_scenes
from rgb2dmp.diagrams.station.viewpoint import build_at_viewpoint
from rgb2dmp.diagrams.unveil.backgrounds import (
    COMMITTED_TEXTURE_SEEDS,
    PHOTO_BACKGROUND,
    default_texture_cache_dir,
)
from rgb2dmp.diagrams.unveil.demonstrator import FIRST_SIDE_RULES, CollectDemonstration
from rgb2dmp.diagrams.unveil.task import (
    UnveilSpec,
    add_scene_arguments,
    checked_background_images,
    scene_record,
    unveil_scenario,
)
from rgb2dmp.system.arguments import check_at_least
from rgb2dmp.system.errors import InputError

__all__ = ["DEMO_BACKGROUNDS", "MIXED_BACKGROUNDS", "slot_episode", "UnveilDemos"]

DEMO_BACKGROUNDS = ("white", "foliage", "shapes", "mixed")
MIXED_BACKGROUNDS = ("white", "foliage", "shapes")


def slot_episode(
    scene_seed: int,
    viewpoint: str,
    background: str,
    slot: int,
    vine: str = "sparse",
    background_images: str | None = None,
):
    """The UnveilSpec a slot's scene is collected in (see the module docstring).

    Args:
        scene_seed: the scene seed (>= len(COMMITTED_TEXTURE_SEEDS) for a textured one).
        viewpoint: "default" or "random".
        background: one of DEMO_BACKGROUNDS; "white" with `background_images`.
        slot: the slot index (picks the "mixed" background).
        vine: the vine generator (`scene.VINES`).
        background_images: a folder of photographs (background "photo"), or None.

    Raises:
        InputError: an unknown background or vine; a background besides the photographs; a
            seed of the success table's busy textures.
    """
    if background not in DEMO_BACKGROUNDS:
        raise InputError(f"--background must be one of {DEMO_BACKGROUNDS}; got {background!r}")
    if background_images is not None:
        if background != "white":
            raise InputError(f"--background {background} and --background-images: give one")
        return UnveilSpec(
            scene_seed, viewpoint, PHOTO_BACKGROUND, vine=vine, background_images=background_images
        )
    if background == "mixed":
        background = MIXED_BACKGROUNDS[slot % len(MIXED_BACKGROUNDS)]
    if background == "white":
        return UnveilSpec(scene_seed, viewpoint, "white", vine=vine)
    if scene_seed in COMMITTED_TEXTURE_SEEDS:
        raise InputError(
            f"scene seed {scene_seed} would texture its demo with a busy texture of the "
            "success table; use seeds >= 1000"
        )
    if background == "foliage":
        return UnveilSpec(
            scene_seed, viewpoint, "busy", str(default_texture_cache_dir()), vine=vine
        )
    return UnveilSpec(scene_seed, viewpoint, "shapes", vine=vine)


class UnveilDemos(DemoTask):
    """The unveil demonstrator's collection (see the module docstring)."""

    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        group.add_argument(
            "--max-tries", type=int, default=8, help="proposals per scene (default 8)"
        )
        group.add_argument(
            "--viewpoint",
            default="default",
            choices=("default", "random"),
            help="the demos' camera viewpoint: the default one, or each scene's random one",
        )
        group.add_argument(
            "--background",
            default="white",
            choices=DEMO_BACKGROUNDS,
            help="the demos' backboard: white, the scene's own foliage or shapes texture, or mixed",
        )
        group.add_argument(
            "--first-side",
            default="tool",
            choices=FIRST_SIDE_RULES,
            help="rule of the demonstrator's first sweep: the tool arm's side, away from the "
            "camera, or towards nearby leaf hinges (preferred_side)",
        )
        add_scene_arguments(group)

    def settings(self, args: argparse.Namespace) -> dict:
        check_at_least(args, {"max_tries": 1})
        return {
            "max_tries": args.max_tries,
            "viewpoint": args.viewpoint,
            "background": args.background,
            "first_side": args.first_side,
            "vine": args.vine,
            "background_images": checked_background_images(args),
        }

    def check_scenes(self, scenes: range, tried_by: str) -> None:
        check_demo_scenes("unveil", "SIM_DEMO_SEEDS", scenes, tried_by)

    def collect_scene(
        self, settings: dict, slot: int, scene_seed: int, variation: int
    ) -> SceneDemo:
        spec = slot_episode(
            scene_seed,
            settings["viewpoint"],
            settings["background"],
            slot,
            settings["vine"],
            settings["background_images"],
        )
        demo, _ = build_at_viewpoint(
            scene_seed,
            spec.viewpoint,
            lambda viewpoint: CollectDemonstration(
                unveil_scenario(spec, viewpoint),
                seed=variation,
                max_tries=settings["max_tries"],
                first_side=settings["first_side"],
            ),
        )
        meta = {**demo.meta, **scene_record(spec)}
        sample = (demo.image, demo.path_px, meta, None) if demo.accepted else None
        return SceneDemo(demo.tries, demo.result.timing, sample)
