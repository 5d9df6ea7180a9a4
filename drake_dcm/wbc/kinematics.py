"""Everything the whole-body controller needs from the plant, from one context update.

Frames: world (W), x forward, z up. Spatial quantities stack [angular; linear].
Drake's quaternion floating joint orders the base velocity as
[w_WP_W (3); v_WP_W (3)], so the pelvis angular velocity is `v[0:3]`.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_dcm.robot.plant import SIDES, RobotModel

_KV = JacobianWrtVariable.kV


@dc.dataclass
class FootKinematics:
    """Sole frame S of one foot: pose in W, spatial Jacobian (6, nv) and bias Jdot v (6,)."""

    p: np.ndarray  # (3,) sole centre in W (m)
    R: np.ndarray  # (3, 3) R_WS
    J: np.ndarray  # (6, nv) [w; v] of S in W
    Jdot_v: np.ndarray  # (6,) bias spatial acceleration
    V: np.ndarray  # (6,) spatial velocity [w; v]
    r_corners: np.ndarray  # (k, 3) contact points relative to p, in W (m)
    corners: np.ndarray  # (k, 3) contact points in W (m)


@dc.dataclass
class WbcKinematics:
    """Dynamics and kinematics at one state (q, v).

    `M vdot + h = B tau + J_c' f` with h = C(q, v) v - tau_g(q).
    """

    q: np.ndarray
    v: np.ndarray
    M: np.ndarray  # (nv, nv), including reflected rotor inertia
    h: np.ndarray  # (nv,)
    feet: dict[str, FootKinematics]
    R_pelvis: np.ndarray  # R_WP
    R_torso: np.ndarray  # R_WT
    w_torso: np.ndarray  # (3,) torso angular velocity in W
    J_torso: np.ndarray  # (3, nv) torso angular-velocity Jacobian
    Jdot_v_torso: np.ndarray  # (3,)
    com: np.ndarray  # (3,) CoM in W (m)
    com_vel: np.ndarray  # (3,) m/s
    k_com: np.ndarray  # (3,) angular momentum about the CoM, in W (kg m^2/s)


class KinematicsEvaluator:
    """Computes `WbcKinematics` with a private plant context (one state update per call)."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.plant = robot.plant
        self.context = self.plant.CreateDefaultContext()
        self._world = self.plant.world_frame()
        self._soles = {side: robot.sole_frame(side) for side in SIDES}
        self._torso = robot.torso.body_frame()
        self._pelvis = robot.pelvis
        self._zero = np.zeros(3)
        self._no_forces = MultibodyForces(self.plant)
        # Uniform gravity is equivalent to accelerating the whole robot upwards at g: with the
        # base accelerating at +g z (world frame) and the joints at rest, inverse dynamics
        # returns C(q, v) v - tau_g(q) in one call.
        self._vdot_gravity = np.zeros(robot.nv)
        self._vdot_gravity[5] = -self.plant.gravity_field().gravity_vector()[2]

    def evaluate(self, q: np.ndarray, v: np.ndarray) -> WbcKinematics:
        plant, ctx, world = self.plant, self.context, self._world
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        M = plant.CalcMassMatrix(ctx)
        h = plant.CalcInverseDynamics(ctx, self._vdot_gravity, self._no_forces)
        feet = {side: self._foot(side, v) for side in SIDES}
        J_torso = plant.CalcJacobianAngularVelocity(ctx, _KV, self._torso, world, world)
        Jdot_v_torso = plant.CalcBiasSpatialAcceleration(
            ctx, _KV, self._torso, self._zero, world, world).rotational()
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        momentum = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, com)
        return WbcKinematics(
            q=q, v=v, M=M, h=h, feet=feet,
            R_pelvis=plant.EvalBodyPoseInWorld(ctx, self._pelvis).rotation().matrix(),
            R_torso=self._torso.CalcPoseInWorld(ctx).rotation().matrix(),
            w_torso=J_torso @ v, J_torso=J_torso, Jdot_v_torso=Jdot_v_torso,
            com=com, com_vel=momentum.translational() / self.robot.mass,
            k_com=momentum.rotational(),
        )

    def _foot(self, side: str, v: np.ndarray) -> FootKinematics:
        plant, ctx, world = self.plant, self.context, self._world
        frame = self._soles[side]
        X = frame.CalcPoseInWorld(ctx)
        J = plant.CalcJacobianSpatialVelocity(ctx, _KV, frame, self._zero, world, world)
        bias = plant.CalcBiasSpatialAcceleration(ctx, _KV, frame, self._zero, world, world)
        Jdot_v = np.empty(6)
        Jdot_v[:3] = bias.rotational()
        Jdot_v[3:] = bias.translational()
        R = X.rotation().matrix()
        p = X.translation()
        r = self.robot.corners[side] @ R.T  # corner offsets in W
        return FootKinematics(p, R, J, Jdot_v, J @ v, r, r + p)


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix: skew(a) @ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
