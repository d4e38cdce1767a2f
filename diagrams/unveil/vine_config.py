"""The unveiling scene's config and records, shared by both vine generators.

`VineSceneConfig` chooses the vine (VINES: "sparse", `rgb2dmp.diagrams.unveil.scene`; "mockup",
`rgb2dmp.diagrams.unveil.ivy_scene`) and its ranges; every generator returns a `VineScene` with
its `Stem` and `Leaf` records (world W, z up, metres; see DEVELOPERS.md "World conventions").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.backgrounds import (
    BACKGROUNDS,
    COMMITTED_TEXTURE_SEEDS,
    PHOTO_BACKGROUND,
    photo_texture_path,
    pick_photo,
    texture_path,
)
from rgb2dmp.diagrams.unveil.vine_parts import BunchLayout, bunch_centre_W

__all__ = [
    "GENERATOR_DEFAULTS",
    "VINES",
    "Leaf",
    "Stem",
    "VineScene",
    "VineSceneConfig",
    "bunch_body_name",
    "checked_config",
    "draw_texture_path",
    "stem_body_name",
    "stem_record",
]

VINES = ("sparse", "mockup")
"""The vine generators `VineSceneConfig.vine` names: "sparse" (`rgb2dmp.diagrams.unveil.scene`),
a few bunches and leaves on a plain branch; "mockup" (`rgb2dmp.diagrams.unveil.ivy_scene`), the
paper's mock-up vine."""

GENERATOR_DEFAULTS = {
    "sparse": {
        "num_bunches": (1, 3),
        "bunch_length": (0.15, 0.20),
        "bunch_width": (0.08, 0.11),
        "berry_radius": (0.0075, 0.0095),
    },
    "mockup": {
        "num_bunches": (1, 4),
        "bunch_length": (0.15, 0.22),
        "bunch_width": (0.09, 0.13),
        "berry_radius": (0.010, 0.013),
    },
}
"""Each vine's own bunch ranges, for the `VineSceneConfig` fields left None (the mock-up's
from the real set: pale bunches about 0.19 m long and 0.1 m wide, berries 2-2.5 cm across)."""
_BUNCH_RANGES = (("bunch_length", 0.10, 0.25), ("bunch_width", 0.05, 0.15))
_BUNCH_RANGES += (("berry_radius", 0.005, 0.013),)


@dataclass
class VineSceneConfig:
    """Parameters of the random vine; every value range is inclusive.

    Attributes:
        background: Backboard look: "white", "busy" (a foliage-like texture), "shapes" (a
            distractor texture of random shapes) or "photo" (one of the photographs in
            ``background_images``, picked by the seed); the textures are
            :mod:`rgb2dmp.diagrams.unveil.backgrounds`'.
        texture_cache_dir: For "busy": None draws one of the committed textures
            ``models/textures/busy_<k>.png`` (k from the seed); a folder generates a texture
            for the scene seed into it instead (unlimited variety). "shapes" always draws the
            scene seed's texture, into this folder or the default cache; "photo" writes the
            photograph's texture there.
        vine: The vine generator, one of VINES.
        background_images: For "photo" (and only for it): a folder of photographs
            (`backgrounds.photo_files`).
        num_bunches: (min, max) number of grape bunches, within [1, 3] (sparse) or [1, 4]
            (mockup); None: the vine's own (GENERATOR_DEFAULTS).
        bunch_length: (min, max) bunch length (m), within [0.10, 0.25]; None: the vine's own.
        bunch_width: (min, max) width of the bunch at its shoulders (m), within [0.05, 0.15];
            None: the vine's own.
        berry_radius: (min, max) berry radius (m), within [0.005, 0.013]; None: the vine's own.
        stem_length: (min, max) visible stem length, branch to bunch top (m), within
            [0.03, 0.10].
        stem_radius: Stem radius (m), in [0.002, 0.008].
        occluding_leaves: (min, max) leaves hung over the target stem, within [1, 3].
        extra_leaves: (min, max) further leaves along the branch, within [0, 6].
        leaf_length: (min, max) leaf blade length (m), within [0.08, 0.15].
        leaf_areal_density: Leaf mass per blade area (kg/m^2), in [0.05, 2.0].
        leaf_stiffness: (min, max) hinge spring stiffness (N m/rad), within [0.005, 1.0].
        leaf_damping_ratio: Hinge damping as a fraction of critical damping, in [0.05, 2.0].
        leaf_rest_tilt: Largest in-plane tilt of a leaf at rest from hanging straight down
            (rad), in [0, 0.6].
        leaf_friction: Coulomb friction coefficient of leaves, in [0.1, 1.5].
        task_plane_x: x (m) of the task plane, the mean plane of the leaves, in [-0.10, -0.03].
    """

    background: str = "white"
    texture_cache_dir: str | None = None
    vine: str = "sparse"
    background_images: str | None = None
    num_bunches: tuple[int, int] | None = None
    bunch_length: tuple[float, float] | None = None
    bunch_width: tuple[float, float] | None = None
    berry_radius: tuple[float, float] | None = None
    stem_length: tuple[float, float] = (0.04, 0.07)
    stem_radius: float = 0.0035
    occluding_leaves: tuple[int, int] = (1, 2)
    extra_leaves: tuple[int, int] = (1, 3)
    leaf_length: tuple[float, float] = (0.09, 0.14)
    leaf_areal_density: float = 0.35
    leaf_stiffness: tuple[float, float] = (0.02, 0.04)
    leaf_damping_ratio: float = 0.5
    leaf_rest_tilt: float = 0.25
    leaf_friction: float = 0.6
    task_plane_x: float = -0.05

    def validate(self) -> None:
        """Raises ValueError naming the first field out of its documented range."""
        if self.background not in BACKGROUNDS:
            raise ValueError(f"background: expected one of {BACKGROUNDS}, got {self.background!r}")
        if (self.background == PHOTO_BACKGROUND) != (self.background_images is not None):
            raise ValueError(
                f"background_images: expected a folder with background {PHOTO_BACKGROUND!r} and "
                f"None with any other; got {self.background_images!r} with {self.background!r}"
            )
        if self.vine not in VINES:
            raise ValueError(f"vine: expected one of {VINES}, got {self.vine!r}")
        most_bunches = 4 if self.vine == "mockup" else 3
        if self.num_bunches is not None:
            sdf_text.check_range("num_bunches", self.num_bunches, 1, most_bunches, integer=True)
        for name, lo, hi in _BUNCH_RANGES:
            if getattr(self, name) is not None:
                sdf_text.check_range(name, getattr(self, name), lo, hi)
        sdf_text.check_range("stem_length", self.stem_length, 0.03, 0.10)
        sdf_text.check_value("stem_radius", self.stem_radius, 0.002, 0.008)
        sdf_text.check_range("occluding_leaves", self.occluding_leaves, 1, 3, integer=True)
        sdf_text.check_range("extra_leaves", self.extra_leaves, 0, 6, integer=True)
        sdf_text.check_range("leaf_length", self.leaf_length, 0.08, 0.15)
        sdf_text.check_value("leaf_areal_density", self.leaf_areal_density, 0.05, 2.0)
        sdf_text.check_range("leaf_stiffness", self.leaf_stiffness, 0.005, 1.0)
        sdf_text.check_value("leaf_damping_ratio", self.leaf_damping_ratio, 0.05, 2.0)
        sdf_text.check_value("leaf_rest_tilt", self.leaf_rest_tilt, 0.0, 0.6)
        sdf_text.check_value("leaf_friction", self.leaf_friction, 0.1, 1.5)
        sdf_text.check_value("task_plane_x", self.task_plane_x, -0.10, -0.03)


@dataclass
class Stem:
    """One stem and the bunch hanging from it.

    Attributes:
        body_name: Name of the stem body (a thin cylinder), in the scene's model instance.
        bunch_body_name: Name of the bunch body.
        top_W: Stem top (on the branch), shape (3,), world (m).
        bottom_W: Stem bottom (bunch top), shape (3,), world (m).
        radius: Stem radius (m).
        bunch_length: Bunch length (m), from ``bottom_W`` down.
        bunch_centre_W: Centre of the bunch's bounding box, shape (3,), world (m).
        num_berries: Number of berry spheres in the bunch.
    """

    body_name: str
    bunch_body_name: str
    top_W: np.ndarray
    bottom_W: np.ndarray
    radius: float
    bunch_length: float
    bunch_centre_W: np.ndarray
    num_berries: int


@dataclass
class Leaf:
    """One leaf on its spring hinge.

    Attributes:
        body_name: Name of the leaf body.
        joint_name: Name of its revolute joint (axis world +x, position 0 at rest).
        hinge_W: Hinge point, shape (3,), world (m).
        length: Blade length (m).
        width: Blade width (m).
        rest_tilt: In-plane rotation of the resting leaf about +x from hanging straight down
            (rad).
        mass: Mass (kg).
        stiffness: Spring stiffness (N m/rad).
        damping: Joint damping (N m s/rad).
        spring_reference: Spring reference angle (rad) that balances gravity at q = 0.
        blade_centre_W: Blade centre at rest, shape (3,), world (m).
        occludes: Index into ``VineScene.stems`` of the stem this leaf was hung over, or -1.
        body_names: Every body of the leaf, the blade last (a petiole chain's); empty for a
            single body, ``body_name``.
        joint_names: Every joint of the leaf from the support out; empty for the one hinge,
            ``joint_name``.
    """

    body_name: str
    joint_name: str
    hinge_W: np.ndarray
    length: float
    width: float
    rest_tilt: float
    mass: float
    stiffness: float
    damping: float
    spring_reference: float
    blade_centre_W: np.ndarray
    occludes: int
    body_names: tuple[str, ...] = ()
    joint_names: tuple[str, ...] = ()

    def all_body_names(self) -> tuple[str, ...]:
        """The names of every body of the leaf."""
        return self.body_names or (self.body_name,)


@dataclass
class VineScene:
    """A generated vine scene.

    Attributes:
        seed: The seed it was made from.
        config: The (validated, copied) config used.
        sdf: SDFormat 1.9 text of ONE model; root link ``base``, coordinates in world.
        model_name: Name of the model in ``sdf``.
        task_plane_point_W: A point of the task plane, shape (3,), world (m).
        task_plane_normal_W: Unit normal of the task plane pointing to the robots (-x).
        stems: Stems with their bunches.
        leaves: Leaves on spring hinges.
        target_index: Index into ``stems`` of the bunch nearest the image centre from the
            default viewpoint.
        background: "white", "busy" or "shapes".
        texture_path: Absolute path of the backboard texture PNG, or None for white.
        branch_points_W: Branch polyline, shape (n, 3), world (m).
        lights: LightParameters of the camera's renderer; empty for its default headlight.
    """

    seed: int
    config: VineSceneConfig
    sdf: str
    model_name: str
    task_plane_point_W: np.ndarray
    task_plane_normal_W: np.ndarray
    stems: list[Stem]
    leaves: list[Leaf]
    target_index: int
    background: str
    texture_path: str | None
    branch_points_W: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    lights: tuple = ()

    @property
    def target(self) -> Stem:
        """The target stem, ``stems[target_index]``."""
        return self.stems[self.target_index]

    def occluding_leaves(self) -> list[Leaf]:
        """The leaves hung over the target stem (``occludes == target_index``)."""
        return [leaf for leaf in self.leaves if leaf.occludes == self.target_index]

    def BodyLabels(self, plant, model_instance) -> dict[str, int]:
        """Render label values of every stem, bunch and leaf (and ``base``) in ``plant``.

        MultibodyPlant labels each registered geometry with its body's index (the default
        when the SDF gives no ``(label, id)``), so the values depend on what else is in the
        plant; look them up here rather than assuming them.

        Args:
            plant: The MultibodyPlant the scene's SDF was added to.
            model_instance: The scene's model instance.

        Returns:
            {body name: label value as it appears in RgbdSensor's label image}.
        """
        names = ["base"] + [s.body_name for s in self.stems]
        names += [s.bunch_body_name for s in self.stems]
        names += [name for leaf in self.leaves for name in leaf.all_body_names()]
        return {n: int(plant.GetBodyByName(n, model_instance).index()) for n in names}


def stem_body_name(i: int) -> str:
    return f"stem_{i}"


def bunch_body_name(i: int) -> str:
    return f"bunch_{i}"


def checked_config(config: VineSceneConfig | None) -> VineSceneConfig:
    """A validated copy of ``config`` (None: the defaults) with the vine's own bunch ranges
    where it leaves them None; raises ValueError naming a field."""
    if config is not None and not isinstance(config, VineSceneConfig):
        raise ValueError(f"config: expected a VineSceneConfig, got {type(config).__name__}")
    config = dataclasses.replace(config) if config is not None else VineSceneConfig()
    config.validate()
    for name, value in GENERATOR_DEFAULTS[config.vine].items():
        if getattr(config, name) is None:
            setattr(config, name, value)
    return config


def draw_texture_path(rng: np.random.Generator, seed: int, config: VineSceneConfig) -> str | None:
    """The backboard texture's absolute path, or None for "white".

    "busy" without a cache folder draws one of the committed textures; "photo" takes the
    photograph of ``seed`` (`pick_photo`, on its own stream: ``rng`` draws nothing, so the
    vine is the white board's); otherwise the texture of ``seed`` is generated into the cache
    folder if it is not there yet.
    """
    if config.background == "white":
        return None
    if config.background == PHOTO_BACKGROUND:
        photo = pick_photo(config.background_images, seed)
        return str(photo_texture_path(photo, config.texture_cache_dir))
    if config.background == "busy" and config.texture_cache_dir is None:
        k = int(rng.integers(len(COMMITTED_TEXTURE_SEEDS)))
        return str(texture_path(COMMITTED_TEXTURE_SEEDS[k]))
    return str(texture_path(seed, config.texture_cache_dir, kind=config.background))


def stem_record(i: int, bunch: BunchLayout) -> Stem:
    """The `Stem` of bunch ``i`` (bodies ``stem_<i>`` and ``bunch_<i>``)."""
    return Stem(
        stem_body_name(i),
        bunch_body_name(i),
        np.array(bunch.stem_top_W),
        np.array(bunch.stem_bottom_W),
        bunch.stem_radius,
        bunch.length,
        bunch_centre_W(bunch),
        len(bunch.berry_radii),
    )
