"""The station's scenario: Drake config structs plus the project's own settings, from YAML.

A scenario file (``diagrams/station/scenarios/unveil.yaml``, ``clutter.yaml``: the "grasp"
task's) is loaded with `pydrake.common.yaml.yaml_load_typed` on top of the dataclass defaults,
then an optional override string is loaded on top of that. A malformed file raises an InputError
(a ValueError, `rgb2dmp.system.errors`) that names the file and the (dotted) key that failed.

`Scenario.task` names a task of the registry (`rgb2dmp.diagrams.tasks`); the task's
`StationLayout` gives the type and the defaults of `Scenario.scene_config`.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the field types at run time.

import copy
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydrake.common.schema import Rotation, Transform
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RollPitchYaw
from pydrake.multibody.parsing import ModelDirective
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.sensors import CameraConfig
from pydrake.visualization import VisualizationConfig

from rgb2dmp.diagrams.station.layout import StationLayout
from rgb2dmp.diagrams.tasks import get_task, task_names
from rgb2dmp.system.errors import InputError

__all__ = [
    "SCENARIOS_DIR",
    "ArmConfig",
    "DiffIkConfig",
    "dump_scenario",
    "load_scenario",
    "Scenario",
    "ViewpointConfig",
]

SCENARIOS_DIR = Path(__file__).resolve().parent / "scenarios"
"""Folder of the committed scenario files."""


def _default_plant_config() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(
        time_step=0.002,
        discrete_contact_approximation="sap",
        contact_model="hydroelastic_with_fallback",
    )


def _default_camera_config() -> CameraConfig:
    # RealSense-like colour intrinsics: fx = fy = 615 px at 640 x 480 (about 55 x 43 degrees),
    # principal point at the image centre (CameraConfig's default when center_x/y are unset).
    config = CameraConfig(
        name="camera",
        width=640,
        height=480,
        rgb=True,
        depth=True,
        label=True,
        renderer_name="vtk",
        renderer_class="RenderEngineVtk",
        clipping_near=0.01,
        clipping_far=10.0,
        z_near=0.05,
        z_far=5.0,
        fps=30.0,
    )
    config.focal = CameraConfig.FocalLength(x=615.0, y=615.0)
    config.X_PB = Transform(base_frame="camera_mount::camera_optical")
    return config


def _default_visualization_config() -> VisualizationConfig:
    return VisualizationConfig(
        publish_period=1.0 / 32.0,
        publish_contacts=False,
        publish_proximity=False,
        enable_alpha_sliders=False,
    )


def _pose(xyz: list[float], rpy_deg: list[float]) -> Transform:
    return Transform(
        translation=np.asarray(xyz, dtype=float),
        rotation=Rotation(RollPitchYaw(np.deg2rad(rpy_deg))),
    )


@dataclass
class ViewpointConfig:
    """Where the camera arm holds the camera (conventions in `rgb2dmp.diagrams.station.viewpoint`).

    Attributes:
        distance: camera to the view centre p_WV along the optical axis (m), 0.5 to 1.0.
        yaw_deg: tilt about the world vertical through p_WV (degrees).
        pitch_deg: tilt about the camera's horizontal axis through p_WV (degrees; positive: the
            camera moves up and looks down).
    """

    distance: float = 0.68
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0


@dataclass
class ArmConfig:
    """One UR5 of the station.

    Attributes:
        X_WB: pose of the arm's base_link in world (m; rotation as !Rpy in degrees).
        kp: PD stiffness per joint (N m / rad), shape (6,); SAP PD actuators.
        kd: PD damping per joint (N m s / rad), shape (6,).
        q_seeds: IK seeds (rad), each shape (6,); the first is the preferred posture.
        gravity_compensation: add the arm's gravity torques as feed-forward actuation.
    """

    X_WB: Transform = field(default_factory=Transform)
    kp: list[float] = field(default_factory=lambda: [4000.0, 4000.0, 2000.0, 400.0, 400.0, 200.0])
    kd: list[float] = field(default_factory=lambda: [200.0, 200.0, 100.0, 20.0, 20.0, 10.0])
    q_seeds: list[list[float]] = field(default_factory=list)
    gravity_compensation: bool = True


def _default_camera_arm() -> ArmConfig:
    deg = np.deg2rad
    return ArmConfig(
        X_WB=_pose([-1.25, 0.0, 0.8], [0.0, 0.0, 0.0]),
        q_seeds=[
            deg([0.0, -90.0, 90.0, 0.0, 90.0, 0.0]).tolist(),
            deg([0.0, -90.0, -90.0, 0.0, -90.0, 0.0]).tolist(),
            deg([0.0, -60.0, 120.0, -60.0, 90.0, 0.0]).tolist(),
            deg([0.0, -120.0, -90.0, -60.0, -90.0, 0.0]).tolist(),
        ],
    )


def _default_tool_arm() -> ArmConfig:
    deg = np.deg2rad
    return ArmConfig(
        X_WB=_pose([-0.6, -0.3, 0.7], [0.0, 0.0, 0.0]),
        q_seeds=[
            # The family that occludes the camera least over the viewed area (~6 % mean).
            deg([28.0, 38.0, -114.0, -104.0, -118.0, 0.0]).tolist(),
            deg([0.0, -90.0, 90.0, 0.0, 90.0, 0.0]).tolist(),
            deg([0.0, -60.0, 120.0, -60.0, 90.0, 0.0]).tolist(),
            deg([0.0, -120.0, -90.0, -60.0, -90.0, 0.0]).tolist(),
        ],
    )


@dataclass
class DiffIkConfig:
    """Differential IK of the tool arm (Drake's DifferentialInverseKinematicsIntegrator).

    Attributes:
        time_step: integration period (s).
        max_tool_speed: end-effector translational speed limit per axis (m/s).
        max_tool_angular_speed: end-effector angular speed limit (rad/s).
        max_joint_speed: joint speed limit (rad/s), at most the UR5's pi.
    """

    time_step: float = 0.01
    max_tool_speed: float = 0.5
    max_tool_angular_speed: float = 1.5
    max_joint_speed: float = 3.0


@dataclass
class Scenario:
    """Everything MakeStation needs.

    Attributes:
        task: a task name of `rgb2dmp.diagrams.tasks.task_names()`: "unveil" (vine scene,
            unveiling gripper) or "grasp" (table, RG2-like gripper); its `StationLayout` is
            what the station builds.
        scene_seed: seed of the randomised scene (same seed, same scene).
        scene: use the task's generated scene; False builds the station in an empty world
            (plus `directives`).
        plant_config: MultibodyPlantConfig (SAP, 2 ms steps by default).
        camera: CameraConfig of the wrist camera (640 x 480, fx = fy = 615 px, colour, depth and
            label); X_PB.base_frame names the frame it is attached to.
        visualization: VisualizationConfig for Meshcat (used only when a Meshcat is given).
        directives: extra models (ModelDirective list) added after the robots and the scene.
        viewpoint: where the camera arm holds the camera.
        camera_arm: the camera arm.
        tool_arm: the tool arm.
        tool_home_offset: the tool's start pose, as the offset of the tool frame from the view
            centre p_WV in the untilted camera axes (m: right, down, into the plane); the tool
            has the task's home orientation (unveil: facing into the plane; clutter: the planar
            grasp's, approach axis horizontal along world +x).
        diff_ik: differential IK settings of the tool arm.
        gripper_kp: PD stiffness of each RG2-like finger (N/m); its 40 N effort limit bounds the
            grip force.
        gripper_kd: PD damping of each RG2-like finger (N s/m).
        sim_duration: default simulated time of a run (s).
        scene_config: the task's scene settings, of its layout's `scene_config_type`
            (`VineSceneConfig` for "unveil", `ClutterSceneConfig` for "grasp"; YAML lists
            become tuples); None on construction stands for that type's defaults.
    """

    task: str = "unveil"
    scene_seed: int = 0
    scene: bool = True
    plant_config: MultibodyPlantConfig = field(default_factory=_default_plant_config)
    camera: CameraConfig = field(default_factory=_default_camera_config)
    visualization: VisualizationConfig = field(default_factory=_default_visualization_config)
    directives: list[ModelDirective] = field(default_factory=list)
    viewpoint: ViewpointConfig = field(default_factory=ViewpointConfig)
    camera_arm: ArmConfig = field(default_factory=_default_camera_arm)
    tool_arm: ArmConfig = field(default_factory=_default_tool_arm)
    tool_home_offset: list[float] = field(default_factory=lambda: [0.3, 0.2, -0.2])
    diff_ik: DiffIkConfig = field(default_factory=DiffIkConfig)
    gripper_kp: float = 2000.0
    gripper_kd: float = 20.0
    sim_duration: float = 6.0
    scene_config: Any = None

    def __post_init__(self):
        if self.scene_config is None:
            self.scene_config = get_task(self.task).layout.scene_config_type()


SCENE_CONFIG_KEY = "scene_config"
"""The Scenario key holding the scene's config, read here rather than by yaml_load_typed (its
type depends on the task, and the scene configs use postponed annotations and tuples, which
yaml_load_typed does not read)."""


def _task_layout(scenario: Scenario, source: str) -> StationLayout:
    """The station layout of scenario.task.

    Raises:
        InputError: an unknown task (the message names the source and the key).
    """
    if scenario.task not in task_names():
        raise InputError(
            f"scenario {source}: key 'task' must be one of {task_names()}, got {scenario.task!r}"
        )
    return get_task(scenario.task).layout


def _apply_scene_config(config, node: yaml.Node, key: str, source: str):
    """A copy of the scene config `config` with the YAML mapping `node` applied and validated."""
    try:
        values = yaml.safe_load(yaml.serialize(node))
    except yaml.YAMLError as err:
        raise InputError(f"scenario {source}: key {key!r} is invalid: {err}") from err
    if values is None:
        values = {}
    if not isinstance(values, dict):
        raise InputError(f"scenario {source}: key {key!r} must be a mapping, got {values!r}")
    names = {f.name for f in dataclasses.fields(config)}
    changes = {}
    for name, value in values.items():
        if name not in names:
            raise InputError(
                f"scenario {source}: key '{key}.{name}' is unknown; expected one of {sorted(names)}"
            )
        default = getattr(config, name)
        if isinstance(value, list):
            value = tuple(value)
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        changes[name] = value
    result = dataclasses.replace(config, **changes)
    try:
        result.validate()
    except (ValueError, TypeError) as err:
        raise InputError(f"scenario {source}: key {key}.{err}") from err
    return result


def _is_schema_struct(value) -> bool:
    return dataclasses.is_dataclass(value) or hasattr(type(value), "__fields__")


def _find_bad_key(defaults, node: yaml.Node, prefix: str) -> str | None:
    """The dotted key under `node` that yaml_load_typed rejects, searched key by key."""
    if not isinstance(node, yaml.MappingNode):
        return None
    for key_node, value_node in node.value:
        key = str(key_node.value)
        single = yaml.MappingNode("tag:yaml.org,2002:map", [(key_node, value_node)])
        try:
            yaml_load_typed(data=yaml.serialize(single), defaults=copy.deepcopy(defaults))
        except Exception:  # noqa: BLE001 - any rejection marks this key
            child = getattr(defaults, key, None)
            deeper = None
            if child is not None and _is_schema_struct(child):
                deeper = _find_bad_key(child, value_node, f"{prefix}{key}.")
            return deeper or f"{prefix}{key}"
    return None


def _load(defaults: Scenario, text: str, source: str) -> Scenario:
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as err:
        raise InputError(f"scenario {source}: malformed YAML: {err}") from err
    if root is None:
        return copy.deepcopy(defaults)
    if not isinstance(root, yaml.MappingNode):
        raise InputError(f"scenario {source}: the top level must be a mapping of Scenario fields")
    scene_nodes = [v for k, v in root.value if str(k.value) == SCENE_CONFIG_KEY]
    root.value = [(k, v) for k, v in root.value if str(k.value) != SCENE_CONFIG_KEY]
    try:
        scenario = yaml_load_typed(data=yaml.serialize(root), defaults=copy.deepcopy(defaults))
    except Exception as err:  # noqa: BLE001 - re-raised with the file and the key
        key = _find_bad_key(defaults, root, "")
        where = f"key {key!r}" if key else "a key"
        raise InputError(f"scenario {source}: {where} is invalid: {err}") from err
    config_type = _task_layout(scenario, source).scene_config_type
    if not isinstance(scenario.scene_config, config_type):  # another task's: its defaults
        scenario.scene_config = config_type()
    for node in scene_nodes:
        scenario.scene_config = _apply_scene_config(
            scenario.scene_config, node, SCENE_CONFIG_KEY, source
        )
    return scenario


def _validate(scenario: Scenario, source: str) -> None:
    def fail(key: str, expected: str, value) -> None:
        raise InputError(f"scenario {source}: key {key!r} must be {expected}, got {value!r}")

    if not 0.5 <= scenario.viewpoint.distance <= 1.0:
        fail("viewpoint.distance", "in [0.5, 1.0] m", scenario.viewpoint.distance)
    for name in ("camera_arm", "tool_arm"):
        arm: ArmConfig = getattr(scenario, name)
        for gains in ("kp", "kd"):
            values = getattr(arm, gains)
            if len(values) != 6 or min(values) < 0:
                fail(f"{name}.{gains}", "6 non-negative numbers", values)
        for q in arm.q_seeds:
            if len(q) != 6:
                fail(f"{name}.q_seeds", "a list of 6-vectors (rad)", arm.q_seeds)
    if len(scenario.tool_home_offset) != 3:
        fail("tool_home_offset", "a 3-vector (m)", scenario.tool_home_offset)
    if scenario.plant_config.time_step <= 0:
        fail(
            "plant_config.time_step", "positive (a discrete plant)", scenario.plant_config.time_step
        )
    if scenario.diff_ik.time_step <= 0:
        fail("diff_ik.time_step", "positive (s)", scenario.diff_ik.time_step)
    if not 0 < scenario.diff_ik.max_joint_speed <= np.pi:
        fail("diff_ik.max_joint_speed", "in (0, pi] rad/s", scenario.diff_ik.max_joint_speed)
    if scenario.sim_duration <= 0:
        fail("sim_duration", "positive (s)", scenario.sim_duration)


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text that load_scenario(data=...) reads back to an equal scenario.

    yaml_dump_typed writes the Drake-typed fields; the scene config is written as a plain
    mapping (see SCENE_CONFIG_KEY).
    """
    typed_fields = [f for f in dataclasses.fields(Scenario) if f.name != SCENE_CONFIG_KEY]
    schema = dataclasses.make_dataclass(
        "ScenarioWithoutScenes", [(f.name, f.type) for f in typed_fields]
    )
    typed = schema(**{f.name: getattr(scenario, f.name) for f in typed_fields})
    values = dataclasses.asdict(scenario.scene_config)
    scene = {
        SCENE_CONFIG_KEY: {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
    }
    return yaml_dump_typed(typed) + yaml.safe_dump(scene, sort_keys=False, default_flow_style=None)


def load_scenario(
    filename: str | Path | None = None,
    data: str | None = None,
    overrides: str | None = None,
) -> Scenario:
    """Loads a Scenario: defaults, then `filename` or `data`, then `overrides`.

    Args:
        filename: a scenario YAML file; a bare name such as "unveil" or "clutter.yaml" (the
            "grasp" task's) is looked up in SCENARIOS_DIR. At most one of `filename` and `data`.
        data: scenario YAML text.
        overrides: YAML text loaded on top (e.g. "{scene_seed: 3, viewpoint: {distance: 0.8}}").

    Returns:
        A new Scenario (the defaults are never shared with the caller).

    Raises:
        ValueError: both `filename` and `data`.
        InputError: a missing file, malformed YAML or an invalid value (the message names the
            file, or "<data>"/"<overrides>", and the key).
    """
    if filename is not None and data is not None:
        raise ValueError("load_scenario takes at most one of filename and data")
    scenario = Scenario()
    if filename is not None:
        path = Path(filename)
        if not path.exists():
            candidate = SCENARIOS_DIR / (path.name if path.suffix else f"{path.name}.yaml")
            if path.parent == Path(".") and candidate.exists():
                path = candidate
            else:
                raise InputError(f"filename: no scenario file at {str(filename)!r}")
        scenario = _load(scenario, path.read_text(), str(path))
        source = str(path)
    elif data is not None:
        scenario = _load(scenario, data, "<data>")
        source = "<data>"
    else:
        source = "<defaults>"
    if overrides is not None:
        scenario = _load(scenario, overrides, "<overrides>")
        source = f"{source} + <overrides>"
    _validate(scenario, source)
    return scenario
