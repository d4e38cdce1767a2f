"""The robot models: they parse, the UR5 matches its published DH kinematics and masses, the
grippers have their tool frames, and the RG2-like gripper closes with a bounded force."""

import numpy as np
import pytest
from pydrake.geometry import Box, ProximityProperties
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from rgb2dmp.diagrams.station.arm_models import MakeArmModel, MakeParser
from rgb2dmp.models import MODELS_DIR, PACKAGE_XML

URDFS = ["ur5", "camera_mount", "unveil_gripper", "rg2_gripper"]


def _Parse(name: str, time_step: float = 0.0):
    plant = MultibodyPlant(time_step)
    model = MakeParser(plant).AddModels(url=f"package://rgb2dmp/urdf/{name}.urdf")[0]
    return plant, model


def test_package_xml_names_the_package():
    assert PACKAGE_XML.exists()
    assert "<name>rgb2dmp</name>" in PACKAGE_XML.read_text()


@pytest.mark.parametrize("name", URDFS)
def test_every_model_parses(name):
    assert (MODELS_DIR / "urdf" / f"{name}.urdf").exists()
    plant, model = _Parse(name)
    plant.Finalize()
    assert plant.num_bodies() > 1
    assert plant.GetModelInstanceName(model) == name


def _DhForwardKinematics(q):
    """Standard DH of the UR5 (base frame = ur5 base_link rotated by pi about z)."""
    d = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
    a = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
    alpha = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]
    T = np.eye(4)
    for i in range(6):
        ct, st = np.cos(q[i]), np.sin(q[i])
        ca, sa = np.cos(alpha[i]), np.sin(alpha[i])
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a[i] * ct],
                [st, ct * ca, -ct * sa, a[i] * st],
                [0.0, sa, ca, d[i]],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return RigidTransform(RotationMatrix.MakeZRotation(np.pi)).GetAsMatrix4() @ T


def test_ur5_matches_published_kinematics_masses_and_limits():
    plant, model = _Parse("ur5")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", model))
    plant.Finalize()
    assert plant.num_positions() == 6 and plant.num_actuators() == 6
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, (10, 6)):
        plant.SetPositions(context, q)
        X = plant.GetFrameByName("tool0").CalcPoseInWorld(context).GetAsMatrix4()
        np.testing.assert_allclose(X, _DhForwardKinematics(q), atol=1e-12)
    masses = [
        plant.GetBodyByName(name).default_mass()
        for name in (
            "shoulder_link",
            "upper_arm_link",
            "forearm_link",
            "wrist_1_link",
            "wrist_2_link",
            "wrist_3_link",
        )
    ]
    np.testing.assert_allclose(masses, [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879])
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), 2 * np.pi)
    np.testing.assert_allclose(plant.GetPositionLowerLimits(), -2 * np.pi)
    np.testing.assert_allclose(plant.GetVelocityUpperLimits(), np.pi)
    np.testing.assert_allclose(plant.GetEffortUpperLimits(), [150, 150, 150, 28, 28, 28])
    for body_index in plant.GetBodyIndices(model):
        body = plant.get_body(body_index)
        if body.default_mass() > 0:
            M = body.default_spatial_inertia()
            assert M.IsPhysicallyValid()


@pytest.mark.parametrize(
    "kind, length", [("camera_mount", 0.035), ("unveil_gripper", 0.14), ("rg2_gripper", 0.185)]
)
def test_end_effector_frames_lie_on_the_flange_axis(kind, length):
    arm = MakeArmModel(RigidTransform(), kind)
    np.testing.assert_allclose(arm.X_FE.translation(), [0.0, 0.0, length], atol=1e-12)
    np.testing.assert_allclose(arm.X_FE.rotation().matrix(), np.eye(3), atol=1e-12)
    # The arm model lumps the end effector into a payload of the right mass.
    plant, model = _Parse(kind)
    plant.Finalize()
    expected = sum(plant.get_body(b).default_mass() for b in plant.GetBodyIndices(model))
    payload = arm.plant.GetBodyByName("payload")
    assert payload.default_mass() == pytest.approx(expected)


def test_unveil_gripper_fingers_have_a_fixed_aperture():
    plant, model = _Parse("unveil_gripper")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm", model))
    plant.Finalize()
    assert plant.num_positions() == 0
    context = plant.CreateDefaultContext()
    left = plant.GetFrameByName("left_finger").CalcPoseInWorld(context).translation()
    right = plant.GetFrameByName("right_finger").CalcPoseInWorld(context).translation()
    aperture = (left[1] - right[1]) - 2 * 0.008  # capsule radius
    assert aperture == pytest.approx(0.05)


def test_rg2_closing_force_is_limited_by_the_effort_limit():
    """Fingers commanded shut on a 50 mm block stop at the block, each pushing 40 N at most."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=0.002, discrete_contact_approximation="sap"), builder
    )
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    model = MakeParser(plant).AddModels(url="package://rgb2dmp/urdf/rg2_gripper.urdf")[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("body", model))
    block = plant.AddRigidBody(
        "block",
        plant.AddModelInstance("block"),
        SpatialInertia.SolidBoxWithMass(0.1, 0.02, 0.05, 0.05),
    )
    props = ProximityProperties()
    props.AddProperty("material", "coulomb_friction", CoulombFriction(1.0, 1.0))
    plant.RegisterCollisionGeometry(block, RigidTransform(), Box(0.02, 0.05, 0.05), "c", props)
    plant.WeldFrames(plant.world_frame(), block.body_frame(), RigidTransform([0, 0, 0.14]))
    for i in range(plant.num_actuators()):
        plant.get_joint_actuator(JointActuatorIndex(i)).set_controller_gains(
            PdControllerGains(p=2000.0, d=20.0)
        )
    plant.Finalize()
    closed = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(closed.get_output_port(), plant.get_desired_state_input_port(model))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(context, model, [0.045, 0.045])
    simulator.AdvanceTo(1.0)
    q = plant.GetPositions(context, model)
    np.testing.assert_allclose(q, 0.025, atol=3e-3)  # held apart by the 50 mm block
    force = plant.get_net_actuation_output_port(model).Eval(context)
    np.testing.assert_allclose(np.abs(force), 40.0, rtol=0.02)
