"""The nominal walking posture: feet flat, knees bent, CoM at the nominal height."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
from pydrake.solvers import SnoptSolver, SolutionResult, Solve

from drake_dcm.geometry import SIDES, side_sign
from drake_dcm.robot.plant import RobotModel
from drake_dcm.validation import ConfigError

COM_TOLERANCE = 1e-6  # m
#: SNOPT's feasibility tolerance: the orientation constraints are quadratic in the angle, so
#: this keeps the soles flat and the pelvis and torso upright within about 1e-5 rad
FEASIBILITY_TOLERANCE = 1e-10


def nominal_posture(robot: RobotModel) -> np.ndarray:
    """Generalized positions q (nq,) of the nominal standing/walking posture.

    Solved by inverse kinematics: soles flat at (0, +-w/2, 0) with w the
    configured step width, pelvis and torso upright, CoM at
    (0, 0, nominal_com_height) (world frame, m), and the joints as close as
    possible to the configured seed (knees bent). Raises `ConfigError`
    naming the robot's nominal values if the IK fails (the posture is out of
    the legs' reach or the joint limits) or if the pelvis stands below the
    fall height.
    """
    plant = robot.plant
    config = robot.config
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    seed = seed_posture(robot)
    ik = InverseKinematics(plant, context, with_joint_limits=True)
    prog = ik.get_mutable_prog()
    q = ik.q()
    half_width = 0.5 * config.nominal_step_width
    for side in SIDES:
        y = side_sign(side) * half_width
        p = np.array([0.0, y, 0.0])
        ik.AddPositionConstraint(robot.sole_frame(side), np.zeros(3), world, p, p)
        ik.AddOrientationConstraint(robot.sole_frame(side), RotationMatrix(), world,
                                    RotationMatrix(), 0.0)
    for body in (robot.pelvis, robot.torso):
        ik.AddOrientationConstraint(body.body_frame(), RotationMatrix(), world, RotationMatrix(),
                                    0.0)
    com = prog.NewContinuousVariables(3, "com")
    prog.AddConstraint(ComPositionConstraint(plant, None, world, context), np.concatenate([q, com]))
    target = np.array([0.0, 0.0, config.nominal_com_height])
    prog.AddBoundingBoxConstraint(target, target, com)
    prog.AddQuadraticErrorCost(np.eye(robot.nq), seed, q)
    prog.SetInitialGuess(q, seed)
    prog.SetInitialGuess(com, target)
    prog.SetSolverOption(SnoptSolver.id(), "Major feasibility tolerance", FEASIBILITY_TOLERANCE)
    result = Solve(prog)
    if result.get_solution_result() == SolutionResult.kIterationLimit:
        # SNOPT can stop at its iteration limit next to the solution: go on from there.
        prog.SetInitialGuess(q, result.GetSolution(q))
        prog.SetInitialGuess(com, result.GetSolution(com))
        result = Solve(prog)
    q_sol = result.GetSolution(q)
    q_sol[0:4] /= np.linalg.norm(q_sol[0:4])
    plant.SetPositions(context, q_sol)
    error = np.linalg.norm(plant.CalcCenterOfMassPositionInWorld(context) - target)
    if not result.is_success() or error > COM_TOLERANCE:
        raise ConfigError(
            f"robot: no nominal posture with the CoM {config.nominal_com_height:g} m above feet "
            f"{config.nominal_step_width:g} m apart in {config.model_path} (IK "
            f"{result.get_solution_result()}, CoM error {error:.2e} m): change "
            "robot.nominal_com_height, robot.nominal_step_width or robot.nominal_joints")
    pelvis_height = plant.EvalBodyPoseInWorld(context, robot.pelvis).translation()[2]
    if pelvis_height <= config.fall_pelvis_height:
        raise ConfigError(f"robot.fall_pelvis_height = {config.fall_pelvis_height} m: must be "
                          f"below the pelvis height of the nominal posture ({pelvis_height:.3f} m)")
    return q_sol


def seed_posture(robot: RobotModel) -> np.ndarray:
    """Configured joint seeds, upright pelvis at its model height (q, nq)."""
    plant = robot.plant
    context = plant.CreateDefaultContext()
    for name, value in robot.config.nominal_joints.items():
        plant.GetJointByName(name, robot.model_instance).set_angle(context, value)
    X = plant.GetFreeBodyPose(context, robot.pelvis)
    plant.SetFreeBodyPose(context, robot.pelvis, RigidTransform(X.translation()))
    return plant.GetPositions(context)
