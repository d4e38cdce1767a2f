"""A fence between what a policy or controller may read and the ground truth, for tests.

While a `Fence` is up, every read of the ground truth raises `GroundTruthReadError` (and is
kept in `Fence.reads`) unless a judge's code (`JUDGES`) is on the call stack:

- a label image: any output port named ``*label_image`` evaluated from Python; a render of the
  station camera's label image by anything, C++ systems included, is caught by a sentinel the
  fence writes into that port's cache when an episode starts (`StartEpisode`);
- a station plant's or SceneGraph's ports, other than the robot's own instances' (the whole
  state, the body poses, the contact results, the query object);
- the positions or velocities of the whole plant or of the scene's instance, the pose or
  velocity of a scene body (MultibodyPlant, RigidBody and Frame methods);
- the scene's objects (the station's scene is swapped for a proxy that gives only the task's
  givens: the task plane, the table top, the target's kind).

The station is built before the fence applies to it (the world needs its scene); the camera's
depth and colour images, the arms' measured joints and their kinematics stay readable.
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.multibody.plant import MultibodyPlant_
from pydrake.multibody.tree import FixedOffsetFrame_, Frame_, RigidBody_, RigidBodyFrame_
from pydrake.systems.framework import OutputPort_
from pydrake.systems.sensors import RgbdSensor

import rgb2dmp.diagrams.grasp.attempts as grasp_attempts
import rgb2dmp.diagrams.grasp.diagram as grasp_diagram
import rgb2dmp.diagrams.unveil.episode as unveil_module
from rgb2dmp.diagrams.grasp import judge as grasp_judge
from rgb2dmp.diagrams.unveil import success

JUDGES = ((grasp_judge.__file__, ""), (success.__file__, ""))
"""The code that may read the ground truth, as (source file, qualified name prefix): the
grasp's and the unveil's judges."""

ROBOT_INSTANCES = ("camera_arm", "camera_mount", "tool_arm", "tool_gripper")
"""The station's model instances that are the robot."""

GIVEN_SCENE_FIELDS = frozenset(
    {
        "task_plane_point_W",
        "task_plane_normal_W",
        "table_top_z",
        "table_centre_W",
        "table_size_xy",
        "target_kind",
    }
)
"""What a scene tells the robot: the task's plane, the table and the kind asked for."""

SENTINEL = 32100
"""The label value the fence writes into an unrendered label image (no body has it)."""


class GroundTruthReadError(AssertionError):
    """A policy or controller read the ground truth."""


class _FencedScene:
    """A scene that gives the robot's side only GIVEN_SCENE_FIELDS, the judges everything."""

    def __init__(self, scene, fence: Fence):
        object.__setattr__(self, "_scene", scene)
        object.__setattr__(self, "_fence", fence)

    def __getattr__(self, name):
        if name not in GIVEN_SCENE_FIELDS:
            self._fence.Refuse(f"the scene's {name!r}")
        return getattr(self._scene, name)


class Fence:
    """The fence (see the module docstring), put up with pytest's `monkeypatch`."""

    def __init__(self, monkeypatch):
        self.reads: list[str] = []
        self._plants: list = []
        self._scene_graphs: list = []
        self._labels: list = []  # (cache entry, sensor context) with the sentinel in
        self._Patch(monkeypatch)

    # --- the judges' exemption and the refusal ---------------------------------------------

    @staticmethod
    def Judging() -> bool:
        """Whether a judge's code is on the call stack."""
        frame = sys._getframe(1)
        while frame is not None:
            code = frame.f_code
            if any(
                code.co_filename == path and code.co_qualname.startswith(prefix)
                for path, prefix in JUDGES
            ):
                return True
            frame = frame.f_back
        return False

    def Refuse(self, what: str, label: bool = False) -> None:
        """Raises GroundTruthReadError for `what` unless a judge reads it; a judge's read of a
        `label` image first checks the sentinels (none rendered before), then lifts them."""
        if self.Judging():
            if label:
                self.CheckLabels()
                self._labels.clear()
            return
        self.reads.append(what)
        raise GroundTruthReadError(f"the robot's side read {what}")

    def CheckLabels(self) -> None:
        """Records a read for every station label image rendered since its episode started."""
        for entry, context in self._labels:
            value = entry.get_mutable_cache_entry_value(context)
            image = (
                value.GetValueOrThrow()
                if not entry.is_out_of_date(context)
                else value.GetMutableValueOrThrow()
            )
            if not np.all(np.asarray(image.data) == SENTINEL):
                self.reads.append("the camera's label image (rendered)")

    # --- what the fence watches ------------------------------------------------------------

    def _Station(self, station):
        info = station.info
        self._plants += [info.plant, info.render_plant]
        self._scene_graphs += [info.scene_graph, info.render_scene_graph]
        info.scene = _FencedScene(info.scene, self)
        return station

    def Watch(self, built, context) -> None:
        """Writes the sentinel into the label images of `built.diagram`'s cameras in `context`."""
        for sensor in _Sensors(built.diagram):
            port = sensor.label_image_output_port()
            sensor_context = sensor.GetMyContextFromRoot(context)
            entry = port.cache_entry()
            if not entry.is_out_of_date(sensor_context):
                self.reads.append("the camera's label image (rendered before the episode)")
                continue
            image = entry.get_mutable_cache_entry_value(sensor_context).GetMutableValueOrThrow()
            image.mutable_data[:] = SENTINEL
            self._labels.append((entry, sensor_context))

    def _Fenced(self, plant) -> bool:
        return any(plant is p for p in self._plants)

    def _SceneInstance(self, plant, instance) -> bool:
        return plant.GetModelInstanceName(instance) not in (*ROBOT_INSTANCES, "WorldModelInstance")

    def _Port(self, port) -> None:
        name, system = port.get_name(), port.get_system()
        if name.endswith("label_image"):
            self.Refuse(f"output port {name!r}", label=True)
        elif name.startswith(("plant.", "scene_graph.")):
            self.Refuse(f"output port {name!r}")
        elif self._Fenced(system) and not name.startswith(ROBOT_INSTANCES):
            self.Refuse(f"the plant's output port {name!r}")
        elif any(system is g for g in self._scene_graphs):
            self.Refuse(f"the station SceneGraph's output port {name!r}")

    def _Patch(self, monkeypatch) -> None:
        fence = self

        def Wrap(cls, name, check):
            original = getattr(cls, name)

            def Fenced(obj, *args, **kwargs):
                check(obj, *args)
                return original(obj, *args, **kwargs)

            monkeypatch.setattr(cls, name, Fenced)

        for name in ("Eval", "EvalAbstract", "EvalBasicVector"):
            Wrap(OutputPort_[float], name, lambda port, *a: fence._Port(port))

        def States(plant, context=None, instance=None, *rest):
            if fence._Fenced(plant) and (instance is None or fence._SceneInstance(plant, instance)):
                fence.Refuse("the scene's positions or velocities")

        def BodyOf(plant, context, body, *rest):
            if fence._Fenced(plant) and fence._SceneInstance(plant, body.model_instance()):
                fence.Refuse(f"the pose or velocity of {body.name()!r}")

        def Frames(plant, context, *frames):
            for frame in frames:
                BodyOf(plant, context, frame.body())

        plant_class = MultibodyPlant_[float]
        for name in ("GetPositions", "GetVelocities", "GetPositionsAndVelocities"):
            Wrap(plant_class, name, States)
        for name in ("GetFreeBodyPose", "EvalBodyPoseInWorld", "EvalBodySpatialVelocityInWorld"):
            Wrap(plant_class, name, BodyOf)
        Wrap(plant_class, "CalcRelativeTransform", Frames)

        def Body(body, *rest):
            BodyOf(body.GetParentPlant(), None, body)

        for name in ("EvalPoseInWorld", "EvalSpatialVelocityInWorld"):
            Wrap(RigidBody_[float], name, Body)
        for cls in (Frame_[float], RigidBodyFrame_[float], FixedOffsetFrame_[float]):
            for name in ("CalcPoseInWorld", "CalcPose"):
                if name in cls.__dict__:
                    Wrap(cls, name, lambda frame, *rest: Body(frame.body()))

        for module in (grasp_diagram, unveil_module):
            make_station = module.MakeStation
            monkeypatch.setattr(
                module,
                "MakeStation",
                lambda *a, _make=make_station, **k: self._Station(_make(*a, **k)),
            )
        for module in (grasp_attempts, unveil_module):

            def StartEpisode(built, *args, _start=module.StartEpisode):
                context, simulator = _start(built, *args)
                fence.Watch(built, context)
                return context, simulator

            monkeypatch.setattr(module, "StartEpisode", StartEpisode)

    def Check(self) -> None:
        """Raises GroundTruthReadError naming every read since the fence went up."""
        self.CheckLabels()
        if self.reads:
            raise GroundTruthReadError(
                "the robot's side read " + "; ".join(sorted(set(self.reads)))
            )


def _Sensors(diagram):
    """The RgbdSensors in a diagram and its subdiagrams."""
    for system in diagram.GetSystems():
        if isinstance(system, RgbdSensor):
            yield system
        elif hasattr(system, "GetSystems"):
            yield from _Sensors(system)
