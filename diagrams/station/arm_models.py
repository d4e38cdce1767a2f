"""Arm models for control and inverse kinematics.

An *arm model* is a small MultibodyPlant that holds one UR5 welded at its base pose and its end
effector (camera mount or gripper) lumped into one rigid payload welded to the flange. It has
exactly the arm's six joints, so it serves Drake's DifferentialInverseKinematicsIntegrator, the
gravity compensation of the position controller and the InverseKinematics of viewpoints and
tool poses. The end effector's frame of interest (`camera_optical` or `tool`) is kept as the
frame ``E`` at the same pose it has in the full station.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, Frame, ModelInstanceIndex, SpatialInertia
from pydrake.solvers import Solve
from pydrake.systems.framework import Context

from rgb2dmp.models import PACKAGE_XML

__all__ = [
    "ARM_URL",
    "END_EFFECTORS",
    "ArmModel",
    "MakeArmModel",
    "MakeParser",
    "SolveArmIk",
    "ik_seeds",
]

ARM_URL = "package://rgb2dmp/urdf/ur5.urdf"
"""The UR5 model; its flange frame is ``tool0``."""

END_EFFECTORS = {
    "camera_mount": ("package://rgb2dmp/urdf/camera_mount.urdf", "mount_base", "camera_optical"),
    "unveil_gripper": ("package://rgb2dmp/urdf/unveil_gripper.urdf", "palm", "tool"),
    "rg2_gripper": ("package://rgb2dmp/urdf/rg2_gripper.urdf", "body", "tool"),
}
"""End-effector kind -> (model URL, root link welded to the flange, frame of interest E)."""

ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


def MakeParser(plant: MultibodyPlant) -> Parser:
    """A Parser for `plant` that resolves ``package://rgb2dmp/...``."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    return parser


@dataclass
class ArmModel:
    """One UR5 with a lumped end effector, for control and IK (see the module docstring).

    Attributes:
        plant: finalized continuous MultibodyPlant with exactly the arm's 6 joints.
        context: a context of `plant` (scratch space for IK and kinematics).
        arm: the arm's model instance in `plant`.
        frame_E: the end effector's frame of interest, welded to the flange.
        X_WB: pose of the arm's base_link in world.
        X_FE: pose of E in the flange frame tool0.
        end_effector: the end-effector kind (a key of END_EFFECTORS).
    """

    plant: MultibodyPlant
    context: Context
    arm: ModelInstanceIndex
    frame_E: Frame
    X_WB: RigidTransform
    X_FE: RigidTransform
    end_effector: str

    def CalcPose(self, q: Sequence[float]) -> RigidTransform:
        """X_WE for joint positions `q` (rad, shape (6,))."""
        self.plant.SetPositions(self.context, np.asarray(q, dtype=float))
        return self.frame_E.CalcPoseInWorld(self.context)


def _EndEffectorPayload(end_effector: str) -> tuple[SpatialInertia, RigidTransform]:
    """The end effector's spatial inertia about the flange origin and X_FE, at its default pose."""
    url, root, frame_name = END_EFFECTORS[end_effector]
    plant = MultibodyPlant(0.0)
    model = MakeParser(plant).AddModels(url=url)[0]
    root_frame = plant.GetFrameByName(root, model)
    plant.WeldFrames(plant.world_frame(), root_frame)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    bodies = plant.GetBodyIndices(model)
    M_FFo_F = plant.CalcSpatialInertia(context, root_frame, bodies)
    X_FE = plant.GetFrameByName(frame_name, model).CalcPoseInWorld(context)
    return M_FFo_F, X_FE


def MakeArmModel(X_WB: RigidTransform, end_effector: str) -> ArmModel:
    """Builds the arm model of one station arm.

    Args:
        X_WB: pose of the arm's base_link in world.
        end_effector: one of END_EFFECTORS ("camera_mount", "unveil_gripper", "rg2_gripper").

    Returns:
        The ArmModel; its plant is finalized and gravity acts along world -z.

    Raises:
        ValueError: `end_effector` is not a known kind.
    """
    if end_effector not in END_EFFECTORS:
        raise ValueError(
            f"end_effector must be one of {sorted(END_EFFECTORS)}, got {end_effector!r}"
        )
    M_FFo_F, X_FE = _EndEffectorPayload(end_effector)
    plant = MultibodyPlant(0.0)
    arm = MakeParser(plant).AddModels(url=ARM_URL)[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", arm), X_WB)
    flange = plant.GetFrameByName("tool0", arm)
    payload = plant.AddRigidBody("payload", arm, M_FFo_F)
    plant.WeldFrames(flange, payload.body_frame())
    frame_E = plant.AddFrame(FixedOffsetFrame("E", flange, X_FE))
    plant.Finalize()
    return ArmModel(
        plant=plant,
        context=plant.CreateDefaultContext(),
        arm=arm,
        frame_E=frame_E,
        X_WB=X_WB,
        X_FE=X_FE,
        end_effector=end_effector,
    )


def SolveArmIk(
    arm: ArmModel,
    X_WE: RigidTransform,
    q_seeds: Sequence[Sequence[float]],
    what: str,
    position_tolerance: float = 1e-4,
    angle_tolerance: float = 1e-3,
) -> np.ndarray:
    """Joint positions that put the arm's frame E at `X_WE`, by InverseKinematics + Solve.

    Each seed is tried in turn; the IK keeps the solution close to its seed (a quadratic cost),
    so the seed picks the arm's configuration (elbow up, wrist posture).

    Args:
        arm: the arm model.
        X_WE: the desired pose of E in world.
        q_seeds: joint-space seeds (rad), each of shape (6,).
        what: a name for the error message (e.g. "viewpoint distance=0.68 ...").
        position_tolerance: allowed position error (m).
        angle_tolerance: allowed orientation error (rad).

    Returns:
        q, array, shape (6,) (rad).

    Raises:
        ValueError: no seed gives a solution; the message names `what` and X_WE.
    """
    plant, frame_E = arm.plant, arm.frame_E
    p_WE = X_WE.translation()
    for q_seed in q_seeds:
        q_seed = np.asarray(q_seed, dtype=float)
        ik = InverseKinematics(plant, arm.context, with_joint_limits=True)
        ik.AddPositionConstraint(
            frame_E,
            np.zeros(3),
            plant.world_frame(),
            p_WE - position_tolerance,
            p_WE + position_tolerance,
        )
        ik.AddOrientationConstraint(
            plant.world_frame(),
            X_WE.rotation(),
            frame_E,
            RotationMatrix(),
            angle_tolerance,
        )
        q = ik.q()
        ik.prog().AddQuadraticErrorCost(np.eye(6) * 1e-2, q_seed, q)
        ik.prog().SetInitialGuess(q, q_seed)
        result = Solve(ik.prog())
        if result.is_success():
            q_sol = result.GetSolution(q)
            X_err = arm.CalcPose(q_sol).InvertAndCompose(X_WE)
            if (
                np.linalg.norm(X_err.translation()) <= 2 * position_tolerance
                and X_err.rotation().ToAngleAxis().angle() <= 2 * angle_tolerance
            ):
                return q_sol
    raise ValueError(
        f"{what} is unreachable by the {arm.end_effector} arm: no IK solution for "
        f"p_WE = {np.round(p_WE, 4).tolist()} m, rpy = "
        f"{np.round(np.rad2deg(X_WE.rotation().ToRollPitchYaw().vector()), 1).tolist()} deg"
    )


def ik_seeds(q_seeds: Sequence[Sequence[float]]) -> list[np.ndarray]:
    """IK seeds for SolveArmIk: the given ones (rad, each shape (6,)), then 12 fixed random ones
    (uniform in [-pi, pi], seed 0, so the IK's result is repeatable)."""
    rng = np.random.default_rng(0)
    return [np.asarray(q, dtype=float) for q in q_seeds] + list(rng.uniform(-np.pi, np.pi, (12, 6)))
