"""The demonstrator: the analog of a person drawing the unveiling path on the camera image.

A person looking at the image starts the path at the top of the target bunch, by the stem, and
sweeps the leaves that hang over the stem off it, curving up and sideways; the robot executes
the path and the demonstration is kept only if the stem ends unveiled. The demonstrator does the
same from the scene's ground truth (`VineScene`: the target stem, the leaves hung over it and
their hinges):

* The path lives on the tool's plane (the task plane, `insertion_depth` behind the leaves'
  mean plane) and is drawn in the plane's image-aligned axes a (image right) and b (image
  down), then projected into the image with the camera's intrinsics and pose.
* It is an arc about the occluding leaves' mean hinge H: it starts at the bunch top P0 (a few
  millimetres below the stem's bottom; on the mock-up a few centimetres behind it, beside the
  blades) and turns by `end_angle` to one side while its radius
  changes by `radius_ratio` (a sweep that starts sideways and bends upwards, the shape of the
  real demonstrations); each vine has its own nominal sweep and variations (SWEEP_FAMILIES).
  A leaf turns about its hinge, so a finger moving about the hinge stays on the blade and
  carries it round; at the end the finger holds the blade away from the stem
  (the hinge spring presses the blade onto the finger). End angles stay below the leaves'
  joint limit (1.4 rad), past which a blade slips off the finger and springs back.
* It is executed in the unveil diagram as fixed weights (K = 10, fitted to the path in
  normalised image coordinates) and kept if `rgb2dmp.diagrams.unveil.success` says the stem is
  unveiled; otherwise another sweep is proposed: the other side, then seeded variations of
  side, angle, radius growth, curvature and start point.
* The first sweep goes to the tool arm's side (rule "tool", the default: the sim demos of the
  shipped checkpoints) or, with rule "camera", away from the camera's side when the camera looks
  from the tool arm's side by more than CAMERA_SIDE_MARGIN (`preferred_side`); with rule
  "neighbours", towards the side on which more of the other leaves hinge within NEIGHBOUR_REACH
  of the stem, and by rule "camera" where as many hinge on either side.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.episodes.fixed_weights_policy import (
    FixedWeightsPolicy,
    weights_from_pixel_path,
)
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.unveil.episode import (
    MakeUnveilDiagram,
    RunUnveil,
    UnveilDiagram,
    UnveilOptions,
    UnveilResult,
)
from rgb2dmp.system.pinhole import project_world_to_pixel
from rgb2dmp.system.viewpoint import plane_axes

__all__ = [
    "CAMERA_SIDE_MARGIN",
    "FIRST_SIDE_RULES",
    "NEIGHBOUR_REACH",
    "CameraPose",
    "UnveilSceneMeta",
    "DEFAULT_MAX_TRIES",
    "camera_side_angle",
    "Demonstration",
    "neighbour_hinge_balance",
    "neighbours_side",
    "FirstSide",
    "SweepWeights",
    "tool_arm_side",
    "SWEEP_FAMILIES",
    "SweepFamily",
    "SweepParams",
    "CollectDemonstration",
    "nominal_sweep",
    "occluder_hinge",
    "occluder_lean",
    "preferred_side",
    "propose_sweep",
    "sample_sweep",
]

DEFAULT_MAX_TRIES = 8
"""Proposals per scene before the demonstrator gives the scene up."""

N_KERNELS = 10
"""K of the demonstrations (the paper's)."""


@dataclass(frozen=True)
class SweepParams:
    """One proposed sweep (see the module docstring).

    Attributes:
        side: +1 sweeps to image right, -1 to image left.
        end_angle: the arc's final angle about the hinge, from straight down (rad), > 0.
        radius_ratio: final radius / start radius, > 0.
        curvature: exponent of the radius' growth along the path (1: linear in the phase).
        start_drop: start this far below the stem's bottom (m, along image down).
        start_shift: start this far from the stem towards `side` (m; negative: behind it).
    """

    side: int = 1
    end_angle: float = 1.25
    radius_ratio: float = 1.5
    curvature: float = 1.0
    start_drop: float = 0.01
    start_shift: float = 0.0

    def validate(self) -> None:
        """Raises ValueError naming the first bad field."""
        if self.side not in (-1, 1):
            raise ValueError(f"side must be -1 or +1; got {self.side!r}")
        if not 0.2 <= self.end_angle <= 1.4:
            raise ValueError(f"end_angle must be in [0.2, 1.4] rad; got {self.end_angle!r}")
        if not 0.5 <= self.radius_ratio <= 2.5:
            raise ValueError(f"radius_ratio must be in [0.5, 2.5]; got {self.radius_ratio!r}")
        if not 0.2 <= self.curvature <= 5.0:
            raise ValueError(f"curvature must be in [0.2, 5]; got {self.curvature!r}")
        for name in ("start_drop", "start_shift"):
            value = getattr(self, name)
            if not np.isfinite(value) or abs(value) > 0.05:
                raise ValueError(f"{name} must be within +-0.05 m; got {value!r}")


def _on_plane(p_W, plane_point_W, n_W) -> np.ndarray:
    p = np.asarray(p_W, dtype=float)
    return p - n_W * ((p - plane_point_W) @ n_W)


def occluder_hinge(scene) -> np.ndarray:
    """Mean hinge of the leaves hung over the target stem (world, m); the stem top if none."""
    hinges = [leaf.hinge_W for leaf in scene.occluding_leaves()]
    if not hinges:
        return np.asarray(scene.target.top_W, dtype=float)
    return np.mean(np.asarray(hinges, dtype=float), axis=0)


def occluder_lean(scene, a) -> float:
    """How far the occluding leaves' blades lean along the image-right axis `a` (unit, world)
    from their hinges, summed over the leaves (m; > 0: to image right)."""
    return sum(float((leaf.blade_centre_W - leaf.hinge_W) @ a) for leaf in scene.occluding_leaves())


FIRST_SIDE_RULES = ("tool", "camera", "neighbours")
"""How `preferred_side` picks the first sweep's side (see the module docstring)."""

CAMERA_SIDE_MARGIN = 0.05
"""Lateral angle of the camera (rad, about 3 deg) beyond which the sweep goes away from it.

Measured by sweeping each of the 500 random-view demo scenes (seeds 20000-21499) to both sides:
with the camera within this angle of straight on, both sides unveil alike (0.90 vs 0.87 of
142 scenes); looking from the tool arm's side by more, the tool side unveils 0.69 of 169 and
the other side 0.93, and from the other side by more, 0.93 and 0.73 of 189 (a leaf swung
towards the camera's side, being in front of the stem, moves towards the line of sight to the
stem; and the arm ends between the camera and the stem). The first sweep by this rule unveils
0.92 of the 500 scenes (rule "camera"), the tool arm's side alone 0.84 (rule "tool")
(`benchmarks/sweep_sides.py` at commit ec87bf1)."""


def camera_side_angle(scene, X_WC) -> float:
    """The camera's lateral angle about the target stem's bottom (rad): > 0 when the camera
    stands to image right of it (along the plane's image-right axis a), 0 straight in front."""
    a, _ = plane_axes(X_WC, scene.task_plane_normal_W)
    n = np.asarray(scene.task_plane_normal_W, dtype=float)
    n = n / np.linalg.norm(n)
    d = X_WC.translation() - np.asarray(scene.target.bottom_W, dtype=float)
    return float(np.arctan2(d @ a, d @ n))


NEIGHBOUR_REACH = 0.08
"""Lateral distance from the target stem's bottom (m, along the image-right axis) within which
another leaf's hinge counts for rule "neighbours".

Measured by sweeping the 480 random-view scenes of data/unveil_sim_mixed to both sides
(`benchmarks/sweep_sides.py` at commit ec87bf1): where such hinges sit on one side
only, sweeping towards them unveils 154 of 175 scenes and away from them 83 (the rule "camera":
140); the rule "neighbours" unveils 446 of the 480 scenes, the rule "camera" 432. Held out: 455
against 435 of the 480 of data/unveil_sim_mixed2; 89 each of the 100 validation scenes."""


def neighbour_hinge_balance(scene, X_WC, reach: float = NEIGHBOUR_REACH) -> int:
    """How many more of the leaves not hung over the target stem hinge within `reach` (m) of its
    bottom on image right than on image left (along the plane's image-right axis)."""
    a, _ = plane_axes(X_WC, scene.task_plane_normal_W)
    bottom = np.asarray(scene.target.bottom_W, dtype=float)
    offsets = [
        float((np.asarray(leaf.hinge_W, dtype=float) - bottom) @ a)
        for leaf in scene.leaves
        if leaf.occludes != scene.target_index
    ]
    return sum(0.0 < o < reach for o in offsets) - sum(-reach < o < 0.0 for o in offsets)


def neighbours_side(balance: int, camera_side: int) -> int:
    """Rule "neighbours" from a `neighbour_hinge_balance`: towards it, else the rule "camera"'s
    side (+1: image right)."""
    if balance == 0:
        return int(camera_side)
    return 1 if balance > 0 else -1


def tool_arm_side(scene, X_WC, tool_base_W) -> int:
    """The image side the tool arm's base (world) stands on, seen from the target stem's bottom
    (+1: image right, -1: left)."""
    a, _ = plane_axes(X_WC, scene.task_plane_normal_W)
    offset = float((np.asarray(tool_base_W, dtype=float) - scene.target.bottom_W) @ a)
    return 1 if offset >= 0 else -1


def _check_rule(rule: str) -> None:
    if rule not in FIRST_SIDE_RULES:
        raise ValueError(f"first side rule must be one of {FIRST_SIDE_RULES}; got {rule!r}")


def preferred_side(scene, X_WC, tool_base_W=None, rule: str = "tool") -> int:
    """The side the occluding leaves are swept to first (+1: image right, -1: left).

    With `tool_base_W` (the tool arm's base, world): the side the tool arm stands on, so that
    at the end the arm reaches in from that side and its links do not hang in front of the
    stem; with rule "camera", the other side when the camera looks from the tool arm's side by
    more than CAMERA_SIDE_MARGIN; with rule "neighbours", towards the side on which more other
    leaves hinge near the stem (`neighbour_hinge_balance`), by rule "camera" where it is even.
    Without it: the side the occluding leaves already lean to, or, when they hang straight,
    the side away from the nearest other bunch.
    """
    _check_rule(rule)
    if tool_base_W is not None:
        if rule == "neighbours":
            camera_side = preferred_side(scene, X_WC, tool_base_W, "camera")
            return neighbours_side(neighbour_hinge_balance(scene, X_WC), camera_side)
        side = tool_arm_side(scene, X_WC, tool_base_W)
        if rule == "camera" and side * camera_side_angle(scene, X_WC) > CAMERA_SIDE_MARGIN:
            return -side
        return side
    a, _ = plane_axes(X_WC, scene.task_plane_normal_W)
    target = scene.target
    lean = occluder_lean(scene, a)
    if abs(lean) > 0.005:
        return 1 if lean > 0 else -1
    others = [
        float((stem.bottom_W - target.bottom_W) @ a)
        for i, stem in enumerate(scene.stems)
        if i != scene.target_index
    ]
    if others:
        nearest = min(others, key=abs)
        return -1 if nearest > 0 else 1
    return 1


@dataclass(frozen=True)
class SweepFamily:
    """A vine's sweeps: the nominal first proposal and the ranges of the seeded variations.

    Attributes:
        end_angle: the nominal end angle (rad).
        radius_ratio: the nominal radius growth.
        end_angles: (min, max) of the variations' end angle (rad).
        radius_ratios: (min, max) of their radius growth.
        start_shift: the nominal start's shift from the stem towards the sweep's side (m;
            negative: behind it).
        start_shifts: (min, max) of the variations' start shift (m).
    """

    end_angle: float
    radius_ratio: float
    end_angles: tuple[float, float]
    radius_ratios: tuple[float, float]
    start_shift: float = 0.0
    start_shifts: tuple[float, float] = (-0.015, 0.01)


SWEEP_FAMILIES = {
    "sparse": SweepFamily(1.25, 1.5, (0.95, 1.35), (1.2, 1.7)),
    "mockup": SweepFamily(1.4, 0.6, (1.2, 1.4), (0.5, 0.8), -0.035, (-0.045, -0.025)),
}
"""Each vine's sweeps (`VineSceneConfig.vine`). On the sparse vine a finger that starts on the
blades carries them out along a growing radius. On the mock-up the occluders hang from a twig
above the stem with their tips below it, so the finger starts beside them, behind the stem on
the side away from the sweep (a finger that starts inside a blade's collision box pushes it out
the way it came, back over the stem), and moves in towards the twig while it turns (seeds
100-115 at the default view, the nominal sweep to the tool arm's side: 16 of 16 unveiled; with
the start at the stem, 4 of 8 on 100-107)."""


def _family(vine: str) -> SweepFamily:
    if vine not in SWEEP_FAMILIES:
        raise ValueError(f"vine must be one of {sorted(SWEEP_FAMILIES)}; got {vine!r}")
    return SWEEP_FAMILIES[vine]


def nominal_sweep(side: int, vine: str = "sparse") -> SweepParams:
    """The first proposal for a side (+1: image right) on a vine (SWEEP_FAMILIES).

    Raises:
        ValueError: a side other than -1 or +1; an unknown vine.
    """
    family = _family(vine)
    params = SweepParams(
        side=int(side),
        end_angle=family.end_angle,
        radius_ratio=family.radius_ratio,
        start_shift=family.start_shift,
    )
    params.validate()
    return params


def sample_sweep(
    rng: np.random.Generator, preferred_side: int, vine: str = "sparse"
) -> SweepParams:
    """A seeded variation on a vine (SWEEP_FAMILIES): side (preferred with probability 0.6),
    angle, growth, curvature, start point."""
    family = _family(vine)
    side = int(preferred_side) if rng.random() < 0.6 else -int(preferred_side)
    return SweepParams(
        side=side,
        end_angle=float(rng.uniform(*family.end_angles)),
        radius_ratio=float(rng.uniform(*family.radius_ratios)),
        curvature=float(rng.uniform(0.6, 1.8)),
        start_drop=float(rng.uniform(0.0, 0.02)),
        start_shift=float(rng.uniform(*family.start_shifts)),
    )


def propose_sweep(
    scene,
    X_WC,
    intrinsics,
    plane_point_W,
    params: SweepParams,
    n_points: int = 100,
) -> tuple[np.ndarray, np.ndarray]:
    """The sweep's path on the tool's plane and in the image.

    Args:
        scene: the VineScene (ground truth: target stem, leaves, hinges, task plane normal).
        X_WC: the camera pose (RigidTransform, Drake camera frame).
        intrinsics: (fx, fy, cx, cy) in pixels.
        plane_point_W: a point of the tool's plane (m, world); its normal is the scene's.
        params: the sweep.
        n_points: samples at equally spaced phases.

    Returns:
        (path_px, path_W): shapes (n_points, 2) pixels and (n_points, 3) m.

    Raises:
        ValueError: bad params; a start at the hinge.
    """
    params.validate()
    n = np.asarray(scene.task_plane_normal_W, dtype=float)
    n = n / np.linalg.norm(n)
    p_plane = np.asarray(plane_point_W, dtype=float)
    a, b = plane_axes(X_WC, n)
    hinge = _on_plane(occluder_hinge(scene), p_plane, n)
    start = _on_plane(scene.target.bottom_W, p_plane, n)
    start = start + params.start_drop * b + params.side * params.start_shift * a
    d = start - hinge
    r0 = float(np.hypot(d @ a, d @ b))
    if r0 < 0.01:
        raise ValueError(f"the start is {r0 * 1000:.1f} mm from the hinge; no sweep about it")
    phi0 = float(np.arctan2(d @ a, d @ b))  # 0: straight below the hinge
    phi1 = params.side * params.end_angle
    s = np.linspace(0.0, 1.0, n_points)
    phi = phi0 + (phi1 - phi0) * s
    r = r0 * (1.0 + (params.radius_ratio - 1.0) * s**params.curvature)
    path_W = hinge + r[:, None] * (np.sin(phi)[:, None] * a + np.cos(phi)[:, None] * b)
    path_px = project_world_to_pixel(path_W, *intrinsics, X_WC)
    return path_px, path_W


@dataclass
class Demonstration:
    """The outcome of collecting one demonstration.

    Attributes:
        accepted: whether a try unveiled the stem.
        tries: proposals executed (the accepted one included).
        image: the RGB image the camera saw before execution, uint8, (H, W, 3).
        path_px: the accepted path (or the last tried), pixels, shape (N, 2).
        weights: its DMP weights, shape (2, K), normalised image coordinates.
        params: the SweepParams of each try.
        fractions: the visible stem fraction of each try.
        result: the UnveilResult of the accepted (or last) try.
        meta: metadata for `write_sample` (scene seed, camera, task plane, task, n_bunches,
            tries, the sweep's params, the visible fraction; no wall time, so that the same
            seed writes the same bytes).
    """

    accepted: bool
    tries: int
    image: np.ndarray
    path_px: np.ndarray
    weights: np.ndarray
    params: list[SweepParams] = field(default_factory=list)
    fractions: list[float] = field(default_factory=list)
    result: UnveilResult | None = None
    meta: dict = field(default_factory=dict)


def UnveilSceneMeta(unveil: UnveilDiagram, result: UnveilResult) -> dict:
    """The scene's fields of an unveil sample's meta (`rgb2dmp.system.samples`): task, scene
    seed, bunches, target, the camera (intrinsics and the latched X_WC), the task and tool
    planes, the viewpoint and the background, from the diagram and an episode's result."""
    info = unveil.station.info
    camera = info.camera_info
    scene = info.scene
    return {
        "task": "unveil",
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
    }


def _Meta(unveil: UnveilDiagram, result: UnveilResult, demo: Demonstration, first_side: str):
    return {
        **UnveilSceneMeta(unveil, result),
        "first_side": first_side,
        "tries": int(demo.tries),
        "sweep": dataclasses.asdict(demo.params[-1]),
        "visible_stem_fraction": float(result.visible_stem_fraction),
        "visible_stem_fraction_per_try": [round(float(f), 4) for f in demo.fractions],
    }


def CameraPose(unveil: UnveilDiagram):
    """X_WC of the camera in a fresh context of the unveil diagram (its pose at capture)."""
    return unveil.diagram.GetOutputPort("camera.X_WC").Eval(unveil.CreateContext())


def FirstSide(unveil: UnveilDiagram, rule: str = "tool", X_WC=None) -> int:
    """`preferred_side` by `rule` in an unveil diagram's scene, camera pose (CameraPose unless
    given) and tool arm (+1: image right)."""
    info = unveil.station.info
    tool_base_W = info.scenario.tool_arm.X_WB.GetDeterministicValue().translation()
    X_WC = CameraPose(unveil) if X_WC is None else X_WC
    return preferred_side(info.scene, X_WC, tool_base_W, rule)


def SweepWeights(
    unveil: UnveilDiagram, params: SweepParams, X_WC=None
) -> tuple[np.ndarray, np.ndarray]:
    """A sweep in an unveil diagram's scene and camera (CameraPose unless given), for its
    FixedWeightsPolicy.

    Returns:
        (weights, path_px): DMP weights, shape (2, N_KERNELS), normalised image coordinates;
        the path, pixels, shape (100, 2).
    """
    info = unveil.station.info
    camera = info.camera_info
    intrinsics = (camera.focal_x(), camera.focal_y(), camera.center_x(), camera.center_y())
    X_WC = CameraPose(unveil) if X_WC is None else X_WC
    path_px, _ = propose_sweep(info.scene, X_WC, intrinsics, unveil.plane_point_W, params)
    return weights_from_pixel_path(path_px, unveil.image_size_wh, N_KERNELS), path_px


def CollectDemonstration(
    scenario: Scenario,
    *,
    seed: int,
    max_tries: int = DEFAULT_MAX_TRIES,
    options: UnveilOptions | None = None,
    first_side: str = "tool",
) -> Demonstration:
    """Proposes sweeps for the scenario's scene until one unveils the stem.

    The diagram is built once (a FixedWeightsPolicy whose weights are set per try); every try
    runs a fresh episode from the same initial state.

    Args:
        scenario: an "unveil" scenario (scene_seed picks the scene).
        seed: seeds the variations after the two nominal tries.
        max_tries: proposals before giving up, >= 1.
        options: the unveil diagram's options.
        first_side: the first sweep's side rule, one of FIRST_SIDE_RULES.

    Returns:
        The Demonstration (accepted or not).
    """
    if isinstance(max_tries, bool) or not isinstance(max_tries, (int, np.integer)):
        raise ValueError(f"max_tries must be an integer >= 1; got {max_tries!r}")
    if max_tries < 1:
        raise ValueError(f"max_tries must be >= 1; got {max_tries}")
    _check_rule(first_side)
    rng = np.random.default_rng(seed)
    policy = FixedWeightsPolicy(np.zeros((2, N_KERNELS)))
    policy.set_name("demonstrator")
    unveil = MakeUnveilDiagram(scenario, policy, options=options)
    X_WC = CameraPose(unveil)
    preferred = FirstSide(unveil, first_side, X_WC)
    demo = Demonstration(
        accepted=False, tries=0, image=np.zeros(0), path_px=np.zeros((0, 2)), weights=np.zeros(0)
    )
    result = None
    vine = scenario.scene_config.vine
    for k in range(int(max_tries)):
        if k == 0:
            params = nominal_sweep(preferred, vine)
        elif k == 1:
            params = nominal_sweep(-preferred, vine)
        else:
            params = sample_sweep(rng, preferred, vine)
        weights, _ = SweepWeights(unveil, params, X_WC)

        def configure(root, weights=weights):
            policy.SetWeights(policy.GetMyMutableContextFromRoot(root), weights)

        result = RunUnveil(unveil, configure=configure)
        if k == 0:
            # The scene before any motion: the same in every try (up to a few pixels of the
            # renderer's state), kept from the first, as a fresh episode of the scene sees it.
            demo.image = result.image_before
        demo.tries = k + 1
        demo.params.append(params)
        demo.fractions.append(float(result.visible_stem_fraction))
        demo.path_px, demo.weights = result.path_px, weights
        if result.success:
            demo.accepted = True
            break
    demo.result = result
    demo.meta = _Meta(unveil, result, demo, first_side)
    return demo
