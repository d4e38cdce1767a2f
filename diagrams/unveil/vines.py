"""The vine generators by name (`VineSceneConfig.vine`): "sparse" and "mockup"."""

from __future__ import annotations

from rgb2dmp.diagrams.unveil.ivy_scene import make_mockup_scene
from rgb2dmp.diagrams.unveil.scene import make_vine_scene
from rgb2dmp.diagrams.unveil.vine_config import VineScene, VineSceneConfig

__all__ = ["make_unveil_scene"]


def make_unveil_scene(seed: int, config: VineSceneConfig | None = None) -> VineScene:
    """The scene of ``seed`` by the generator ``config.vine`` names (None: the defaults).

    Raises:
        ValueError: a bad seed or config field (the message names it).
    """
    if config is not None and config.vine == "mockup":
        return make_mockup_scene(seed, config)
    return make_vine_scene(seed, config)
