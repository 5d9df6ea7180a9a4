"""Everything the whole-body controller needs from the plant, from one context update.

Frames: world (W), x forward, z up. Spatial quantities stack [angular; linear].
Drake's quaternion floating joint orders the base positions as [quaternion (4);
p_WP (3)] and velocities as [w_WP_W (3); v_WP_W (3)], so the pelvis angular
velocity is `v[0:3]`.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_dcm.geometry import SIDES, plant_gravity
from drake_dcm.robot.plant import RobotModel

_KV = JacobianWrtVariable.kV


@dc.dataclass(slots=True)
class FootKinematics:
    """Sole frame S of one foot: pose in W, spatial Jacobian (6, nv) and bias Jdot v (6,)."""

    p: np.ndarray  # (3,) sole centre in W (m)
    R: np.ndarray  # (3, 3) R_WS
    J: np.ndarray  # (6, nv) [w; v] of S in W
    Jdot_v: np.ndarray  # (6,) bias spatial acceleration
    V: np.ndarray  # (6,) spatial velocity [w; v]


@dc.dataclass(slots=True)
class WbcKinematics:
    """Dynamics and kinematics at one state (q, v).

    `M vdot + h = B tau + J_c' f` with h = C(q, v) v - tau_g(q). `X_feet`
    stacks the soles' poses in `SIDES` order, `J_feet` their Jacobians,
    likewise `Jdot_v_feet`, `V_feet`, `r_corners` and `corners`; `arms` stacks the
    contact points' lever arms for the QP's wrench maps; `foot(side)`
    views them one foot at a time.
    """

    q: np.ndarray
    v: np.ndarray
    M: np.ndarray  # (nv, nv), including reflected rotor inertia
    h: np.ndarray  # (nv,)
    X_feet: np.ndarray  # (len(SIDES), 3, 4): [R_WS | p_WS] of each sole
    J_feet: np.ndarray  # (6 * len(SIDES), nv)
    Jdot_v_feet: np.ndarray  # (6 * len(SIDES),)
    V_feet: np.ndarray  # (6 * len(SIDES),)
    r_corners: np.ndarray  # (nc, 3) contact points relative to their sole centre, in W (m)
    corners: np.ndarray  # (nc, 3) contact points in W (m)
    arms: np.ndarray  # (2 nc, 3): r_corners, then corners - com (m; r_corners is a view)
    R_pelvis: np.ndarray  # R_WP
    p_pelvis: np.ndarray  # (3,) pelvis origin in W (m)
    R_torso: np.ndarray  # R_WT
    w_torso: np.ndarray  # (3,) torso angular velocity in W
    J_torso: np.ndarray  # (3, nv) torso angular-velocity Jacobian
    Jdot_v_torso: np.ndarray  # (3,)
    com: np.ndarray  # (3,) CoM in W (m)
    com_vel: np.ndarray  # (3,) m/s
    k_com: np.ndarray  # (3,) angular momentum about the CoM, in W (kg m^2/s)
    calc_time: float = 0.0  # s of wall-clock time it took to compute (for timing reports)

    def foot(self, side: str) -> FootKinematics:
        """One sole's `FootKinematics`: views of the stacked arrays (made when asked for: most
        ticks need one foot or none)."""
        j = SIDES.index(side)
        rows = slice(6 * j, 6 * j + 6)
        X = self.X_feet[j]
        return FootKinematics(X[:, 3], X[:, :3], self.J_feet[rows], self.Jdot_v_feet[rows],
                              self.V_feet[rows])

    @property
    def feet(self) -> dict[str, FootKinematics]:
        """`foot(side)` of every side."""
        return {side: self.foot(side) for side in SIDES}


class KinematicsEvaluator:
    """Computes `WbcKinematics` from a plant context that holds the state.

    It keeps no context of its own: the caller owns the (scratch) plant
    context, as the WBC system does in a cache entry.
    """

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.plant = robot.plant
        self._world = self.plant.world_frame()
        self._soles = [robot.sole_frame(side) for side in SIDES]
        self._torso = robot.torso.body_frame()
        if robot.pelvis.floating_positions_start() != 0:
            raise ValueError("KinematicsEvaluator: the pelvis quaternion must lead q")
        self._zero = np.zeros(3)
        self._no_forces = MultibodyForces(self.plant)
        counts = {len(robot.corners[side]) for side in SIDES}
        if len(counts) != 1 or len(SIDES) != 2:
            raise ValueError("KinematicsEvaluator: two feet with the same number of corners")
        self._k = counts.pop()
        self._nc = 2 * self._k
        self._J_feet_shape = (12, robot.nv)
        self._corners = np.array([robot.corners[side] for side in SIDES])  # (feet, k, 3) in S
        # Uniform gravity is equivalent to accelerating the whole robot upwards at g: with the
        # base accelerating at +g z (world frame) and the joints at rest, inverse dynamics
        # returns C(q, v) v - tau_g(q) in one call.
        self._vdot_gravity = np.zeros(robot.nv)
        self._vdot_gravity[5] = plant_gravity(self.plant)

    def at_state(self, x: np.ndarray):
        """A new plant context holding state x = [q; v] (for one-off evaluations)."""
        ctx = self.plant.CreateDefaultContext()
        self.plant.SetPositionsAndVelocities(ctx, x)
        return ctx

    def evaluate(self, ctx) -> WbcKinematics:
        """The bundle at the state of the plant context `ctx`."""
        plant, world, zero, nq = self.plant, self._world, self._zero, self.robot.nq
        (left, right), torso, corners_S = self._soles, self._torso, self._corners
        x = plant.GetPositionsAndVelocities(ctx)
        v = x[nq:]
        M = plant.CalcMassMatrix(ctx)
        h = plant.CalcInverseDynamics(ctx, self._vdot_gravity, self._no_forces)
        # Both soles unrolled (`SIDES` order), into C-ordered buffers: J_feet.dot(v) below
        # sums in the order it always has.
        X = np.empty((2, 3, 4))  # [R_WS | p_WS] of each sole
        X[0] = left.CalcPoseInWorld(ctx).GetAsMatrix34()
        X[1] = right.CalcPoseInWorld(ctx).GetAsMatrix34()
        J_feet, Jdot_v_feet = np.empty(self._J_feet_shape), np.empty(12)
        J_feet[:6] = plant.CalcJacobianSpatialVelocity(ctx, _KV, left, zero, world, world)
        J_feet[6:] = plant.CalcJacobianSpatialVelocity(ctx, _KV, right, zero, world, world)
        Jdot_v_feet[:6] = plant.CalcBiasSpatialAcceleration(ctx, _KV, left, zero, world,
                                                            world).get_coeffs()
        Jdot_v_feet[6:] = plant.CalcBiasSpatialAcceleration(ctx, _KV, right, zero, world,
                                                            world).get_coeffs()
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        # Lever arms: the corner offsets from their sole centres (in W), then the corners
        # relative to the CoM.
        k, nc = self._k, self._nc
        arms = np.empty((2 * nc, 3))
        corners = np.empty((nc, 3))
        corners_S[0].dot(X[0, :, :3].T, out=arms[:k])
        corners_S[1].dot(X[1, :, :3].T, out=arms[k:nc])
        np.add(arms[:k], X[0, :, 3], out=corners[:k])
        np.add(arms[k:nc], X[1, :, 3], out=corners[k:])
        np.subtract(corners, com, out=arms[nc:])
        J_torso = plant.CalcJacobianAngularVelocity(ctx, _KV, torso, world, world)
        momentum = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, com).get_coeffs()
        return WbcKinematics(
            x[:nq], v, M, h, X, J_feet, Jdot_v_feet, J_feet.dot(v), arms[:nc], corners, arms,
            quaternion_rotation(*x[:4].tolist()), x[4:7],
            torso.CalcPoseInWorld(ctx).GetAsMatrix34()[:, :3], J_torso.dot(v), J_torso,
            plant.CalcBiasSpatialAcceleration(ctx, _KV, torso, zero, world,
                                              world).get_coeffs()[:3],
            com, momentum[3:] / self.robot.mass, momentum[:3])


def quaternion_rotation(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix of the quaternion (w, x, y, z), normalised first."""
    s = 2.0 / (w * w + x * x + y * y + z * z)
    wx, wy, wz, xx, xy, xz, yy, yz, zz = (s * w * x, s * w * y, s * w * z, s * x * x, s * x * y,
                                          s * x * z, s * y * y, s * y * z, s * z * z)
    return np.array([[1.0 - yy - zz, xy - wz, xz + wy],
                     [xy + wz, 1.0 - xx - zz, yz - wx],
                     [xz - wy, yz + wx, 1.0 - xx - yy]])


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix: skew(a) @ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
